"""The trigger's parameter table, its validation, and the compiled ``Params``.

The table is data (F Prime style): every parameter has a stable numeric id, a
short id of at most 16 characters (the MAVLink ``param_id`` limit), a name that
carries its unit, the unit, an allowed range, a default, a description and its
source. :func:`build_params` validates a mapping of values against the table,
reports every problem at once (unknown keys, wrong types, out-of-range values,
cross-checks between parameters), and converts durations to whole ticks of the
sample rate and precomputes every derived constant, so that :func:`flightsw.step`
needs only + - * / and comparisons.

Pure and stdlib-only: no file is read here (``sim.fsw_config`` reads TOML).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from enum import IntEnum
from typing import NamedTuple


class BackupKind(IntEnum):
    """What the backup deploy is counted from (parameter ``backup_kind``).

    ``ENTRY_TIMER``: ``backup_delay_s`` after entry detection. ``PEAK_TIMER``:
    ``backup_after_peak_s`` after the held peak's tick once the peak has passed (the entry
    timer until then). ``SENSED_VELOCITY``: once the sensed velocity loss since entry
    detection reaches ``backup_velocity_loss_fraction`` x V_E (the entry timer stays as
    the fail-safe of a silent sensor).
    """

    ENTRY_TIMER = 0
    PEAK_TIMER = 1
    SENSED_VELOCITY = 2


class FilterKind(IntEnum):
    """Deceleration filter (parameter ``filter_kind``)."""

    NONE = 0
    BOXCAR = 1
    FIRST_ORDER = 2
    MEDIAN = 3


#: Fixed buffer sizes of the state (the filter window and the peak-persistence
#: window are at most this many samples; the deploy vote window at most 16).
FILTER_MAX = 9
PERSISTENCE_MAX = 16
VOTE_MAX = 16
N_CHANNELS_MAX = 3


class ParameterError(ValueError):
    """Invalid parameter values; ``problems`` lists every one found."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = list(problems)
        text = (self.problems[0] if len(self.problems) == 1 else
                f"{len(self.problems)} problems:\n" + "\n".join(f"  - {p}" for p in problems))
        super().__init__(text)


class Parameter(NamedTuple):
    """One row of the parameter table."""

    number: int
    param_id: str
    name: str
    unit: str
    minimum: float
    maximum: float
    default: float | int | str
    description: str
    source: str
    kind: str = "float"  # "float", "int" or "choice"
    choices: tuple[str, ...] = ()
    open_minimum: bool = False
    open_maximum: bool = False

    def range_text(self) -> str:
        """The allowed range, in the parameter's unit."""
        if self.kind == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        lo = "(" if self.open_minimum else "["
        hi = ")" if self.open_maximum else "]"
        unit = "" if self.unit == "1" else f" {self.unit}"
        return f"{lo}{self.minimum:g}, {self.maximum:g}{hi}{unit}"


_P = Parameter
#: The parameter table. Numbers are append-only: never renumber or reuse one.
PARAMETERS: tuple[Parameter, ...] = (
    _P(1, "FSW_RATE_HZ", "sample_rate_hz", "Hz", 1.0, 1000.0, 100.0,
       "accelerometer sample rate; one step() per sample tick",
       "mission-specific (100 Hz: Table 1's sampled column, docs/reference.md section 4)"),
    _P(2, "FSW_N_CHAN", "n_channels", "1", 1, N_CHANNELS_MAX, 3,
       "accelerometer channels in use (1 single, 2 mean, 3 mid-value select)",
       "redundancy design", kind="int"),
    _P(3, "FSW_VALID_MIN", "valid_min_mps2", "m/s^2", -1.0e4, 0.0, -3000.0,
       "smallest plausible axial specific force; below is an invalid sample",
       "sensor range plausibility"),
    _P(4, "FSW_VALID_MAX", "valid_max_mps2", "m/s^2", 0.0, 1.0e4, 3000.0,
       "largest plausible axial specific force; above is an invalid sample",
       "sensor range plausibility"),
    _P(5, "FSW_STUCK_S", "stuck_time_s", "s", 0.0, 60.0, 0.2,
       "a channel repeating one value this long while another moves is stale",
       "fault scenario F10", open_minimum=True),
    _P(6, "FSW_DIS_ABS", "disagree_abs_mps2", "m/s^2", 0.0, 1000.0, 5.0,
       "disagreement tolerance, absolute part", "redundancy design", open_minimum=True),
    _P(7, "FSW_DIS_FRAC", "disagree_fraction", "1", 0.0, 1.0, 0.10,
       "disagreement tolerance, fraction of the selected value (the larger part applies)",
       "redundancy design"),
    _P(8, "FSW_DIS_S", "disagree_time_s", "s", 0.0, 60.0, 0.1,
       "a channel disagreeing with the mid-value this long is voted out (latched until arming)",
       "fault scenario F1b", open_minimum=True),
    _P(9, "FSW_FILT_KIND", "filter_kind", "1", 0, 0, "median",
       "deceleration filter", "fault scenario F5, F6", kind="choice",
       choices=("none", "boxcar", "first_order", "median")),
    _P(10, "FSW_FILT_LEN", "filter_length", "1", 1, FILTER_MAX, 5,
       "samples in the boxcar or median window", "fault scenario F5, F6", kind="int"),
    _P(11, "FSW_FILT_TAU", "filter_time_constant_s", "s", 0.0, 10.0, 0.05,
       "first-order filter time constant (alpha = 1 - exp(-dt/tau), precomputed)",
       "fault scenario F6", open_minimum=True),
    _P(12, "FSW_ONSET", "onset_threshold_mps2", "m/s^2", 0.0, 1000.0, 30.0,
       "filtered deceleration above this (persistently) is entry", "second note: the trigger "
       "is armed before entry and sees the rise", open_minimum=True),
    _P(13, "FSW_ONSET_S", "onset_time_s", "s", 0.0, 10.0, 0.1,
       "persistence of the onset condition", "fault scenario F4", open_minimum=True),
    _P(14, "FSW_PK_PERS_S", "peak_persistence_s", "s", 0.0, 1.0, 0.15,
       "a level must hold this long to become the held peak (spikes shorter never do)",
       "fault scenario F5", open_minimum=True),
    _P(15, "FSW_PK_HYST", "peak_hysteresis_fraction", "1", 0.0, 0.5, 0.05,
       "fall below the held peak, as a fraction of it, that counts toward peak passed",
       "second note: deploy only after the peak", open_minimum=True),
    _P(16, "FSW_PK_CONF_S", "peak_confirm_time_s", "s", 0.0, 10.0, 0.2,
       "persistence of the fall below the peak", "second note", open_minimum=True),
    _P(17, "FSW_PK_MIN", "min_peak_mps2", "m/s^2", 0.0, 1.0e4, 100.0,
       "smallest plausible peak deceleration", "Allen-Eggers a_max (second note Eq 5)",
       open_minimum=True),
    _P(18, "FSW_RISE", "rise_margin_fraction", "1", 0.0, 10.0, 0.10,
       "rise above the level at entry detection that proves the peak was seen",
       "fault scenario F12", open_minimum=True),
    _P(19, "FSW_RATIO", "deploy_ratio", "1", 0.0, 1.0, 0.12,
       "a/a_max at which to deploy, after the peak", "second note Eq 7 (12%)",
       open_minimum=True, open_maximum=True),
    _P(20, "FSW_AOA_BIAS", "aoa_bias", "1", -0.5, 0.5, 0.02,
       "ratio bias for a body axis oscillating in angle of attack: deploy at "
       "ratio * (1 - aoa_bias) * peak; positive where the reading after the peak is low "
       "(a slender body), negative where it is high (a blunt capsule whose axial "
       "accelerometer reads the axial force; docs/validation.md's 6-DOF study)",
       "second note (20 deg reads ~2% low); the default is the note's slender body"),
    _P(21, "FSW_VOTE_M", "deploy_vote_m", "1", 1, VOTE_MAX, 3,
       "deploy when M of the last N filtered samples are at or below the threshold",
       "fault scenario F6", kind="int"),
    _P(22, "FSW_VOTE_N", "deploy_vote_n", "1", 1, VOTE_MAX, 5,
       "vote window N", "fault scenario F6", kind="int"),
    _P(23, "FSW_BACKUP_S", "backup_delay_s", "s", 0.0, 3600.0, 25.0,
       "backup deploy this long after entry detection", "fault scenario F1, F9, F12",
       open_minimum=True),
    _P(24, "FSW_ARM_TO_S", "arm_timeout_s", "s", 0.0, 36000.0, 70.0,
       "backup deploy this long after arming when entry is never detected",
       "fault scenario F1 (inverted sensors)", open_minimum=True),
    _P(25, "FSW_WIN_T_MIN", "peak_window_min_s", "s", 0.0, 3600.0, 2.0,
       "earliest plausible peak after entry detection", "expected-window check"),
    _P(26, "FSW_WIN_T_MAX", "peak_window_max_s", "s", 0.0, 3600.0, 20.0,
       "latest plausible peak after entry detection", "expected-window check",
       open_minimum=True),
    _P(27, "FSW_VE_MPS", "expected_entry_velocity_mps", "m/s", 0.0, 2.0e4, 7620.0,
       "design entry velocity V_E", "second note (25,000 ft/s)", open_minimum=True),
    _P(28, "FSW_WIN_DV_MIN", "peak_velocity_loss_min_fraction", "1", 0.0, 1.0, 0.25,
       "smallest plausible sensed velocity loss from entry detection to the peak, / V_E",
       "Allen-Eggers: V*/V_E = exp(-1/2), a loss of 0.39 V_E (second note Eq 5)"),
    _P(29, "FSW_WIN_DV_MAX", "peak_velocity_loss_max_fraction", "1", 0.0, 2.0, 0.47,
       "largest plausible sensed velocity loss from entry detection to the peak, / V_E",
       "Allen-Eggers (second note Eq 5); catches a common-mode scale error (fault scenario F9)",
       open_minimum=True),
    _P(30, "FSW_BACKUP_KIND", "backup_kind", "1", 0, 0, "entry_timer",
       "what the backup deploy is counted from: entry_timer (backup_delay_s after entry "
       "detection), peak_timer (backup_after_peak_s after the held peak, once passed) or "
       "sensed_velocity (backup_velocity_loss_fraction x V_E of sensed velocity loss since "
       "entry detection); the entry timer stays as the fail-safe of the other two",
       "docs/flight_software.md, backup choices (issue 30)", kind="choice",
       choices=("entry_timer", "peak_timer", "sensed_velocity")),
    _P(31, "FSW_BACKUP_PK_S", "backup_after_peak_s", "s", 0.0, 3600.0, 60.0,
       "with backup_kind = peak_timer: backup deploy this long after the held peak's time",
       "mission-specific: the default is a placeholder, read only with its backup_kind; fsw "
       "design --mission derives it from the corridor (docs/flight_software.md)",
       open_minimum=True),
    _P(32, "FSW_BACKUP_DV", "backup_velocity_loss_fraction", "1", 0.0, 1.0, 0.95,
       "with backup_kind = sensed_velocity: backup deploy once the sensed velocity loss "
       "since entry detection reaches this fraction of V_E (sensed: gravity's gain is not "
       "in it; the design calibrates the fraction on the corridor's truth)",
       "Allen-Eggers: the velocity at a deceleration ratio is a fixed fraction of V_E "
       "(second note Eq 7); mission-specific: the default is a placeholder, read only with "
       "its backup_kind; fsw design --mission derives it from the corridor",
       open_minimum=True, open_maximum=True),
)

PARAMETERS_BY_NAME: dict[str, Parameter] = {p.name: p for p in PARAMETERS}
PARAMETERS_BY_ID: dict[str, Parameter] = {p.param_id: p for p in PARAMETERS}


def _check_table() -> None:
    numbers = [p.number for p in PARAMETERS]
    ids = [p.param_id for p in PARAMETERS]
    if len(set(numbers)) != len(numbers) or len(set(ids)) != len(ids):
        raise RuntimeError("parameter table: duplicate number or param_id")
    if any(len(i) > 16 for i in ids):
        raise RuntimeError("parameter table: a param_id is longer than 16 characters")


_check_table()


class Params(NamedTuple):
    """Validated parameters in the form ``step`` uses: ticks and precomputed constants."""

    sample_rate_hz: float
    sample_period_s: float
    n_channels: int
    valid_min_mps2: float
    valid_max_mps2: float
    stuck_ticks: int
    disagree_abs_mps2: float
    disagree_fraction: float
    disagree_ticks: int
    filter_kind: FilterKind
    filter_length: int
    filter_alpha: float
    onset_threshold_mps2: float
    onset_ticks: int
    peak_persistence_ticks: int
    peak_hysteresis_fraction: float
    peak_confirm_ticks: int
    min_peak_mps2: float
    rise_margin_fraction: float
    deploy_ratio: float
    aoa_bias: float
    deploy_threshold_factor: float
    deploy_vote_m: int
    deploy_vote_n: int
    backup_delay_ticks: int
    backup_kind: BackupKind
    backup_after_peak_ticks: int
    backup_velocity_loss_mps: float
    arm_timeout_ticks: int
    peak_window_min_ticks: int
    peak_window_max_ticks: int
    peak_velocity_loss_min_mps: float
    peak_velocity_loss_max_mps: float


def default_values() -> dict[str, float | int | str]:
    """The table's defaults, ``{name: value}``."""
    return {p.name: p.default for p in PARAMETERS}


def shown(value: object) -> str:
    """``repr(value)`` for a message, an integer of more than 30 digits abbreviated (one
    beyond a float's range can be written in a file; printing it whole helps no one)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**30:
        try:
            digits = len(str(abs(value)))
        except ValueError:  # past Python's 4,300-digit conversion limit
            digits = math.floor(math.log10(abs(value))) + 1
        return f"{'a negative' if value < 0 else 'an'} integer of {digits} digits"
    return repr(value)


def _check_value(p: Parameter, value: object, problems: list[str]) -> object:
    if p.kind == "choice":
        if not isinstance(value, str) or value not in p.choices:
            problems.append(f"'{p.name}' = {shown(value)} is not {p.range_text()}")
            return None
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        problems.append(f"'{p.name}' must be a number ({p.unit}), got {value!r}")
        return None
    if isinstance(value, float):
        if p.kind == "int" and not value.is_integer():
            problems.append(f"'{p.name}' = {value!r} must be a whole number; allowed "
                            f"{p.range_text()}")
            return None
        if not math.isfinite(value):
            problems.append(f"'{p.name}' = {value!r} is not finite; allowed {p.range_text()}")
            return None
    # compared as given: an integer is exact here, even one beyond a float's range
    low = value < p.minimum or (p.open_minimum and value == p.minimum)
    high = value > p.maximum or (p.open_maximum and value == p.maximum)
    if low or high:
        unit = "(dimensionless)" if p.unit == "1" else p.unit
        hint = ""
        if p.unit == "1" and p.maximum <= 2.0 and 1.0 < value <= 100.0:
            hint = f" (a percentage? give {value / 100:g} for {value:g}%)"
        problems.append(f"'{p.name}' = {shown(value)} {unit} is out of range; allowed "
                        f"{p.range_text()}{hint} ({p.description})")
        return None
    return int(value) if p.kind == "int" else float(value)


#: A product of seconds and rate within this many ticks of a whole number is that number
#: (0.3 s at 100 Hz is 30 ticks, though 0.3 * 100 is 30.000000000000004 in doubles).
TICK_TOLERANCE = 1e-9


def seconds_to_ticks(seconds: float, rate_hz: float, *, round_up: bool, minimum: int) -> int:
    """The one rule from a duration to whole sample ticks.

    Parameters
    ----------
    seconds : float
        The duration, s.
    rate_hz : float
        The sample rate, Hz.
    round_up : bool
        True for a time that must pass before something happens (a persistence, a
        timer, a watchdog): never shorter than asked. False for a bound that must not be
        exceeded (a window's early edge, a largest clock advance): never longer.
    minimum : int
        The fewest ticks returned (1 where a duration of no ticks would mean "never", 0
        where no ticks is a meaning of its own: a window that opens at once).

    Returns
    -------
    int
        ``ceil`` or ``floor`` of ``seconds * rate_hz``, a product within
        :data:`TICK_TOLERANCE` of a whole number taken as that number.
    """
    product = seconds * rate_hz
    ticks = (math.ceil(product - TICK_TOLERANCE) if round_up
             else math.floor(product + TICK_TOLERANCE))
    return max(minimum, ticks)


def build_params(values: Mapping[str, object] | None = None) -> Params:
    """Validate parameter values and compile them into :class:`Params`.

    Parameters
    ----------
    values : mapping, optional
        ``{name: value}``; missing names take the table's default. Units are
        those in the names (``onset_threshold_mps2`` is m/s^2).

    Returns
    -------
    Params

    Raises
    ------
    ParameterError
        Every unknown key, bad type, out-of-range value and failed cross-check,
        each naming key, value, unit and allowed range.
    """
    import difflib

    values = dict(values or {})
    problems: list[str] = []
    for key in values:
        if key not in PARAMETERS_BY_NAME:
            close = difflib.get_close_matches(key, list(PARAMETERS_BY_NAME), n=2, cutoff=0.6)
            hint = f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""
            problems.append(f"unknown parameter '{key}'{hint}")
    v: dict[str, object] = {}
    for p in PARAMETERS:
        got = _check_value(p, values.get(p.name, p.default), problems)
        if got is not None:
            v[p.name] = got
    # every cross-check whose parameters are individually valid runs, whatever else failed
    _cross_check(v, problems)
    if problems:
        raise ParameterError(problems)
    rate = float(v["sample_rate_hz"])  # type: ignore[arg-type]

    def ticks(name: str, round_up: bool = True) -> int:
        # durations round up to whole ticks: a persistence is never shorter than asked
        return seconds_to_ticks(float(v[name]), rate, round_up=round_up,  # type: ignore[arg-type]
                                minimum=1 if round_up else 0)

    tau = float(v["filter_time_constant_s"])  # type: ignore[arg-type]
    ve = float(v["expected_entry_velocity_mps"])  # type: ignore[arg-type]
    return Params(
        sample_rate_hz=rate,
        sample_period_s=1.0 / rate,
        n_channels=int(v["n_channels"]),  # type: ignore[call-overload]
        valid_min_mps2=float(v["valid_min_mps2"]),  # type: ignore[arg-type]
        valid_max_mps2=float(v["valid_max_mps2"]),  # type: ignore[arg-type]
        stuck_ticks=ticks("stuck_time_s"),
        disagree_abs_mps2=float(v["disagree_abs_mps2"]),  # type: ignore[arg-type]
        disagree_fraction=float(v["disagree_fraction"]),  # type: ignore[arg-type]
        disagree_ticks=ticks("disagree_time_s"),
        filter_kind=FilterKind[str(v["filter_kind"]).upper()],
        filter_length=int(v["filter_length"]),  # type: ignore[call-overload]
        filter_alpha=1.0 - math.exp(-1.0 / (rate * tau)),
        onset_threshold_mps2=float(v["onset_threshold_mps2"]),  # type: ignore[arg-type]
        onset_ticks=ticks("onset_time_s"),
        peak_persistence_ticks=ticks("peak_persistence_s"),
        peak_hysteresis_fraction=float(v["peak_hysteresis_fraction"]),  # type: ignore[arg-type]
        peak_confirm_ticks=ticks("peak_confirm_time_s"),
        min_peak_mps2=float(v["min_peak_mps2"]),  # type: ignore[arg-type]
        rise_margin_fraction=float(v["rise_margin_fraction"]),  # type: ignore[arg-type]
        deploy_ratio=float(v["deploy_ratio"]),  # type: ignore[arg-type]
        aoa_bias=float(v["aoa_bias"]),  # type: ignore[arg-type]
        deploy_threshold_factor=float(v["deploy_ratio"])  # type: ignore[arg-type]
        * (1.0 - float(v["aoa_bias"])),  # type: ignore[arg-type]
        deploy_vote_m=int(v["deploy_vote_m"]),  # type: ignore[call-overload]
        deploy_vote_n=int(v["deploy_vote_n"]),  # type: ignore[call-overload]
        backup_delay_ticks=ticks("backup_delay_s"),
        backup_kind=BackupKind[str(v["backup_kind"]).upper()],
        backup_after_peak_ticks=ticks("backup_after_peak_s"),
        backup_velocity_loss_mps=float(v["backup_velocity_loss_fraction"]) * ve,  # type: ignore[arg-type]
        arm_timeout_ticks=ticks("arm_timeout_s"),
        peak_window_min_ticks=ticks("peak_window_min_s", round_up=False),
        peak_window_max_ticks=ticks("peak_window_max_s"),
        peak_velocity_loss_min_mps=float(v["peak_velocity_loss_min_fraction"]) * ve,  # type: ignore[arg-type]
        peak_velocity_loss_max_mps=float(v["peak_velocity_loss_max_fraction"]) * ve,  # type: ignore[arg-type]
    )


def _cross_check(v: dict[str, object], problems: list[str]) -> None:
    """The checks between parameters; each runs when all its parameters are in ``v``
    (individually valid), so a bad key elsewhere never hides one."""
    f = {k: (float(x) if not isinstance(x, str) else 0.0) for k, x in v.items()}

    def have(*names: str) -> bool:
        return all(n in f for n in names)

    if have("valid_min_mps2", "onset_threshold_mps2", "valid_max_mps2") and not (
            f["valid_min_mps2"] < f["onset_threshold_mps2"] < f["valid_max_mps2"]):
        problems.append(
            f"'onset_threshold_mps2' = {f['onset_threshold_mps2']:g} m/s^2 must lie inside the "
            f"valid range ({f['valid_min_mps2']:g}, {f['valid_max_mps2']:g}) m/s^2")
    if have("onset_threshold_mps2", "min_peak_mps2") and not (
            f["onset_threshold_mps2"] < f["min_peak_mps2"]):
        problems.append(
            f"'min_peak_mps2' = {f['min_peak_mps2']:g} m/s^2 must exceed 'onset_threshold_mps2' "
            f"= {f['onset_threshold_mps2']:g} m/s^2")
    if have("deploy_vote_m", "deploy_vote_n") and f["deploy_vote_m"] > f["deploy_vote_n"]:
        problems.append(f"'deploy_vote_m' = {f['deploy_vote_m']:g} must not exceed "
                        f"'deploy_vote_n' = {f['deploy_vote_n']:g}")
    if have("peak_persistence_s", "sample_rate_hz"):
        rate = f["sample_rate_hz"]
        pers = seconds_to_ticks(f["peak_persistence_s"], rate, round_up=True, minimum=1)
        if pers > PERSISTENCE_MAX:
            problems.append(
                f"'peak_persistence_s' = {f['peak_persistence_s']:g} s is {pers} ticks at "
                f"{rate:g} Hz; at most {PERSISTENCE_MAX} ticks ({PERSISTENCE_MAX / rate:g} s)")
    if have("peak_window_min_s", "peak_window_max_s") and not (
            f["peak_window_min_s"] < f["peak_window_max_s"]):
        problems.append(
            f"'peak_window_min_s' = {f['peak_window_min_s']:g} s must be below "
            f"'peak_window_max_s' = {f['peak_window_max_s']:g} s")
    if have("peak_velocity_loss_min_fraction", "peak_velocity_loss_max_fraction") and not (
            f["peak_velocity_loss_min_fraction"] < f["peak_velocity_loss_max_fraction"]):
        problems.append(
            f"'peak_velocity_loss_min_fraction' = {f['peak_velocity_loss_min_fraction']:g} must "
            f"be below 'peak_velocity_loss_max_fraction' = "
            f"{f['peak_velocity_loss_max_fraction']:g}")
    if have("deploy_ratio", "aoa_bias"):
        factor = f["deploy_ratio"] * (1.0 - f["aoa_bias"])
        if not factor < 1.0:
            problems.append(
                f"'deploy_ratio' * (1 - 'aoa_bias') = {f['deploy_ratio']:g} * (1 - "
                f"{f['aoa_bias']:g}) = {factor:g} must be below 1 (the deploy threshold is that "
                "fraction of the held peak)")


def set_parameter(values: Mapping[str, object], name: str, value: object,
                  armed: bool) -> dict[str, object]:
    """A parameter change, refused once armed (ground command path).

    Parameters
    ----------
    values : mapping
        Current values.
    name : str
        Parameter name (or its short ``param_id``).
    value : object
        New value, in the parameter's unit.
    armed : bool
        True in any mode but safe: changes are refused.

    Returns
    -------
    dict
        The new values (validated with :func:`build_params`).

    Raises
    ------
    ParameterError
        Armed, unknown name, or an invalid resulting set.
    """
    p = PARAMETERS_BY_NAME.get(name) or PARAMETERS_BY_ID.get(name)
    if p is None:
        raise ParameterError([f"unknown parameter '{name}'"])
    if armed:
        raise ParameterError([f"'{p.name}': parameter changes are refused after arming "
                              "(disarm first)"])
    new = dict(values)
    new[p.name] = value
    build_params(new)
    return new

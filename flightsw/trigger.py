"""The peak-hold deployment trigger (second note): a pure state machine.

    state0            = initial_state(params)
    state, out        = step(state, inputs, params)        # once per sample tick
    state, response   = handle_command(state, command, params)   # ground commands

``step`` runs six stages, each a pure function over its own record of the
:class:`State`: :func:`check_channels` and :func:`select_and_vote`
(:class:`ChannelState`), :func:`assess_quality` (:class:`QualityState`),
:func:`run_filter` (:class:`FilterState`), :func:`track_peak`
(:class:`PeakState`) and :func:`decide_mode` (:class:`LogicState`); every run
of consecutive ticks is one :func:`persistence` counter.

Modes (``Mode``) advance safe -> armed -> entry detected -> peak passed ->
deploy commanded; the deploy is latched. Every transition is a row of
:data:`TRANSITIONS` and emits exactly one :class:`EventId`. Events of a tick are
returned as a bit mask (bit ``1 << id``); :data:`EVENTS` gives each id a
severity and a format string over the fields of :func:`telemetry`.

The deploy condition is the note's: after the peak has passed, deploy when
the filtered deceleration a satisfies a <= ratio (1 - aoa_bias) a_peak (second
note Eq 7 gives V/V_E at that ratio), confirmed by an M-of-N vote.

The F Prime shape: a fault is declared with its event in :data:`EVENTS` and
raised with it through one helper; each command has its own handler; every
guard of the mode logic is a named predicate.

Everything here is the numba-compatible subset: NamedTuples of scalars, bools,
IntEnums and fixed tuples; integer ticks; no allocation and no recursion; every
loop bounded by a window or vote length (at most 16); arithmetic, comparisons,
shifts, ``min``/``max``/``abs`` and ``math.isfinite``. Helpers are called by bare
name so ``sim.jit.compile_function(step)`` compiles the whole tree; where numba
needs another form than the readable one, ``sim.jit.STAND_INS`` holds it.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

from flightsw.parameters import BackupKind, FilterKind, Params


class Mode(IntEnum):
    """Trigger mode."""

    SAFE = 0
    ARMED = 1
    ENTRY_DETECTED = 2
    PEAK_PASSED = 3
    DEPLOY_COMMANDED = 4


class DeployReason(IntEnum):
    """Why the deploy was commanded."""

    NONE = 0
    RATIO = 1
    BACKUP_TIMER = 2
    ARM_TIMEOUT = 3
    FORCED = 4
    BACKUP_VELOCITY = 5


class Severity(IntEnum):
    """Event severity."""

    INFO = 0
    WARNING = 1
    FAULT = 2


class EventId(IntEnum):
    """Event ids: append-only (never renumber or reuse; at most 62)."""

    ARMED = 1
    DISARMED = 2
    ENTRY_DETECTED = 3
    PEAK_PASSED = 4
    DEPLOY_RATIO = 5
    DEPLOY_BACKUP_TIMER = 6
    DEPLOY_ARM_TIMEOUT = 7
    DEPLOY_FORCED = 8
    CHANNEL_VOTED_OUT = 9
    CHANNEL_STALE = 10
    CHANNEL_RECOVERED = 11
    CHANNEL_PAIR_DISAGREE = 12
    DATA_INVALID = 13
    DATA_RESUMED = 14
    SATURATION_START = 15
    SATURATION_END = 16
    SPIKE_REJECTED = 17
    SIGN_FAULT = 18
    PEAK_OUTSIDE_TIME_WINDOW = 19
    PEAK_OUTSIDE_VELOCITY_WINDOW = 20
    LATE_ARM_NO_RISE = 21
    PEAK_IMPLAUSIBLE = 22
    PEAK_FROM_SATURATION = 23
    INHIBITED = 24
    INHIBIT_RELEASED = 25
    COMMAND_REJECTED = 26
    FRAME_OUT_OF_ORDER = 27
    DEPLOY_BACKUP_VELOCITY = 28


class Fault(IntEnum):
    """Latched fault flags (bit ``1 << value`` of ``State.faults``), cleared at arming."""

    SIGN = 0
    TIME_WINDOW = 1
    VELOCITY_WINDOW = 2
    NO_RISE = 3
    PEAK_IMPLAUSIBLE = 4
    SATURATED_PEAK = 5
    PAIR_DISAGREE = 6
    VOTED_OUT = 7
    STALE = 8
    INVALID_DATA = 9
    SATURATION = 10
    SPIKE = 11


class EventSpec(NamedTuple):
    """An event id's severity and message, and the fault it latches (F Prime's event
    table: a fault is declared with its event and raised with it, :func:`_raise`)."""

    severity: Severity
    message: str
    fault: Fault | None = None


#: Event table. ``message`` is formatted with the fields of :func:`telemetry`.
EVENTS: dict[EventId, EventSpec] = {
    EventId.ARMED: EventSpec(Severity.INFO, "armed at tick {tick}; history and latches cleared"),
    EventId.DISARMED: EventSpec(Severity.INFO, "disarmed at tick {tick}"),
    EventId.ENTRY_DETECTED: EventSpec(
        Severity.INFO, "entry detected at tick {tick}: filtered {filtered_mps2:.2f} m/s^2"),
    EventId.PEAK_PASSED: EventSpec(
        Severity.INFO, "peak passed at tick {tick}: held peak {peak_mps2:.2f} m/s^2 at tick "
        "{peak_tick}"),
    EventId.DEPLOY_RATIO: EventSpec(
        Severity.INFO, "DEPLOY at tick {tick}: ratio {ratio:.4f} of peak {peak_mps2:.2f} m/s^2"),
    EventId.DEPLOY_BACKUP_TIMER: EventSpec(
        Severity.WARNING, "DEPLOY at tick {tick} by backup timer, {ticks_since_entry} ticks "
        "after entry detection"),
    EventId.DEPLOY_BACKUP_VELOCITY: EventSpec(
        Severity.WARNING, "DEPLOY at tick {tick} by sensed-velocity backup, {ticks_since_entry} "
        "ticks after entry detection (sensed velocity loss reached its designed fraction of "
        "V_E)"),
    EventId.DEPLOY_ARM_TIMEOUT: EventSpec(
        Severity.WARNING, "DEPLOY at tick {tick} by arm timeout: entry never detected"),
    EventId.DEPLOY_FORCED: EventSpec(Severity.WARNING, "DEPLOY at tick {tick} by ground command"),
    EventId.CHANNEL_VOTED_OUT: EventSpec(
        Severity.FAULT, "channel voted out at tick {tick} (disagreement); health {channel_health}",
        fault=Fault.VOTED_OUT),
    EventId.CHANNEL_STALE: EventSpec(
        Severity.WARNING, "channel stale (stuck) at tick {tick}; health {channel_health}",
        fault=Fault.STALE),
    EventId.CHANNEL_RECOVERED: EventSpec(
        Severity.INFO, "stale channel moving again at tick {tick}; health {channel_health}"),
    EventId.CHANNEL_PAIR_DISAGREE: EventSpec(
        Severity.WARNING, "the two channels in use disagree at tick {tick}; using their mean",
        fault=Fault.PAIR_DISAGREE),
    EventId.DATA_INVALID: EventSpec(
        Severity.WARNING, "no valid sample from tick {tick}; health {channel_health}",
        fault=Fault.INVALID_DATA),
    EventId.DATA_RESUMED: EventSpec(Severity.INFO, "valid samples again at tick {tick}"),
    EventId.SATURATION_START: EventSpec(
        Severity.WARNING, "accelerometer saturated at tick {tick}; no decisions while saturated",
        fault=Fault.SATURATION),
    EventId.SATURATION_END: EventSpec(Severity.INFO, "saturation ended at tick {tick}"),
    EventId.SPIKE_REJECTED: EventSpec(
        Severity.WARNING, "spike above the held peak rejected at tick {tick} (shorter than the "
        "persistence window)", fault=Fault.SPIKE),
    EventId.SIGN_FAULT: EventSpec(
        Severity.FAULT, "sustained negative deceleration at tick {tick}: sensor sign inverted?",
        fault=Fault.SIGN),
    EventId.PEAK_OUTSIDE_TIME_WINDOW: EventSpec(
        Severity.FAULT, "peak {peak_ticks_after_entry} ticks after entry detection is outside "
        "the expected window", fault=Fault.TIME_WINDOW),
    EventId.PEAK_OUTSIDE_VELOCITY_WINDOW: EventSpec(
        Severity.FAULT, "sensed velocity loss to the peak {peak_velocity_loss_mps:.1f} m/s is "
        "outside the expected window (common-mode scale error?)", fault=Fault.VELOCITY_WINDOW),
    EventId.LATE_ARM_NO_RISE: EventSpec(
        Severity.FAULT, "peak passed without a rise after entry detection (armed after the "
        "peak?); ratio deploy disabled, backup timer only", fault=Fault.NO_RISE),
    EventId.PEAK_IMPLAUSIBLE: EventSpec(
        Severity.FAULT, "deceleration fell from a peak of {peak_mps2:.2f} m/s^2, below the "
        "plausible minimum; waiting for the backup timer", fault=Fault.PEAK_IMPLAUSIBLE),
    EventId.PEAK_FROM_SATURATION: EventSpec(
        Severity.WARNING, "held peak raised to the saturation level {peak_mps2:.2f} m/s^2 "
        "(a lower bound: the deploy can only come later)", fault=Fault.SATURATED_PEAK),
    EventId.INHIBITED: EventSpec(Severity.WARNING, "deploy inhibited by ground at tick {tick}"),
    EventId.INHIBIT_RELEASED: EventSpec(Severity.INFO, "inhibit released at tick {tick}"),
    EventId.COMMAND_REJECTED: EventSpec(Severity.WARNING, "command rejected at tick {tick}"),
    EventId.FRAME_OUT_OF_ORDER: EventSpec(
        Severity.WARNING, "input frame with a tick not after {tick} ignored"),
}


def fault_bits(events: dict[EventId, EventSpec]) -> tuple[int, ...]:
    """Event id -> the bit of the fault it latches (0: none) in an event table like
    :data:`EVENTS` (each fault latched by one event: ``tests/property`` checks it)."""
    bits = [0] * (max(EventId) + 1)
    for event, spec in events.items():
        if spec.fault is not None:
            bits[event] = 1 << spec.fault
    return tuple(bits)


#: :data:`EVENTS`' faults as bits indexed by event id (a tuple: numba reads it as a constant).
_FAULT_BITS: tuple[int, ...] = fault_bits(EVENTS)


class ChannelHealth(IntEnum):
    """Per-channel health in telemetry."""

    OK = 0
    INVALID = 1
    SATURATED = 2
    STALE = 3
    VOTED_OUT = 4
    UNUSED = 5


class Transition(NamedTuple):
    """A row of the mode transition table."""

    source: Mode
    target: Mode
    event: EventId
    guard: str


#: The transition table (data). ``step`` and ``handle_command`` check every
#: transition they make against it; nothing leaves DEPLOY_COMMANDED.
TRANSITIONS: tuple[Transition, ...] = (
    Transition(Mode.SAFE, Mode.ARMED, EventId.ARMED, "arm command"),
    Transition(Mode.ARMED, Mode.SAFE, EventId.DISARMED, "disarm command"),
    Transition(Mode.ENTRY_DETECTED, Mode.SAFE, EventId.DISARMED, "disarm command"),
    Transition(Mode.PEAK_PASSED, Mode.SAFE, EventId.DISARMED, "disarm command"),
    Transition(Mode.ARMED, Mode.ENTRY_DETECTED, EventId.ENTRY_DETECTED,
               "filtered > onset_threshold for onset_time"),
    Transition(Mode.ENTRY_DETECTED, Mode.PEAK_PASSED, EventId.PEAK_PASSED,
               "peak >= min_peak and filtered < peak (1 - hysteresis) for peak_confirm_time"),
    Transition(Mode.PEAK_PASSED, Mode.DEPLOY_COMMANDED, EventId.DEPLOY_RATIO,
               "M of N filtered <= ratio (1 - aoa_bias) peak; rise seen; not saturated"),
    Transition(Mode.ENTRY_DETECTED, Mode.DEPLOY_COMMANDED, EventId.DEPLOY_BACKUP_TIMER,
               "backup_delay after entry detection; not saturated"),
    Transition(Mode.PEAK_PASSED, Mode.DEPLOY_COMMANDED, EventId.DEPLOY_BACKUP_TIMER,
               "backup_delay after entry detection, or with backup_kind peak_timer "
               "backup_after_peak after the held peak; not saturated"),
    Transition(Mode.ENTRY_DETECTED, Mode.DEPLOY_COMMANDED, EventId.DEPLOY_BACKUP_VELOCITY,
               "backup_kind sensed_velocity: sensed velocity loss since entry detection >= "
               "backup_velocity_loss_fraction V_E; not saturated"),
    Transition(Mode.PEAK_PASSED, Mode.DEPLOY_COMMANDED, EventId.DEPLOY_BACKUP_VELOCITY,
               "backup_kind sensed_velocity: sensed velocity loss since entry detection >= "
               "backup_velocity_loss_fraction V_E; not saturated"),
    Transition(Mode.ARMED, Mode.DEPLOY_COMMANDED, EventId.DEPLOY_ARM_TIMEOUT,
               "arm_timeout after arming without entry; not saturated"),
    Transition(Mode.ARMED, Mode.DEPLOY_COMMANDED, EventId.DEPLOY_FORCED, "force-deploy command"),
    Transition(Mode.ENTRY_DETECTED, Mode.DEPLOY_COMMANDED, EventId.DEPLOY_FORCED,
               "force-deploy command"),
    Transition(Mode.PEAK_PASSED, Mode.DEPLOY_COMMANDED, EventId.DEPLOY_FORCED,
               "force-deploy command"),
)
_TRANSITION_CODES: tuple[int, ...] = tuple(
    int(t.source) * 10000 + int(t.target) * 100 + int(t.event) for t in TRANSITIONS
)


class Inputs(NamedTuple):
    """One sample tick: up to three axial accelerometer channels.

    Attributes
    ----------
    tick : int
        Sample index (time = tick / sample_rate_hz); must increase.
    accel_mps2 : tuple of 3 float
        Axial specific force, m/s^2, positive decelerating.
    valid : tuple of 3 bool
        The sensor's own validity flag (False: dropout).
    saturated : tuple of 3 bool
        The sensor reports full scale.
    """

    tick: int
    accel_mps2: tuple[float, float, float]
    valid: tuple[bool, bool, bool]
    saturated: tuple[bool, bool, bool]


class Outputs(NamedTuple):
    """What one step commands and reports."""

    deploy: bool
    deploy_reason: DeployReason
    mode: Mode
    events: int


class CommandId(IntEnum):
    """Ground commands."""

    ARM = 1
    DISARM = 2
    FORCE_DEPLOY = 3
    INHIBIT = 4
    RELEASE_INHIBIT = 5


class CommandResult(IntEnum):
    """Command response codes."""

    ACCEPTED = 0
    REJECTED_MODE = 1
    REJECTED_INHIBITED = 2
    REJECTED_UNKNOWN = 3
    REJECTED_NO_CHANGE = 4


class Command(NamedTuple):
    """A ground command, applied before the step of ``tick``."""

    tick: int
    command: int


class CommandResponse(NamedTuple):
    """Accept/reject answer to a command and the events it raised."""

    command: int
    accepted: bool
    result: CommandResult
    events: int


class ChannelState(NamedTuple):
    """Channel checks and the vote: per-channel bookkeeping."""

    last_mps2: tuple[float, float, float]
    same_ticks: tuple[int, int, int]
    disagree_ticks: tuple[int, int, int]
    in_service: tuple[bool, bool, bool]
    stale: tuple[bool, bool, bool]
    health: tuple[ChannelHealth, ChannelHealth, ChannelHealth]
    invalid_count: tuple[int, int, int]
    pair_disagree_ticks: int


class QualityState(NamedTuple):
    """Data quality after selection: the last reading and its flags, the counters."""

    raw_mps2: float
    sample_ok: bool
    saturated: bool
    last_ok_tick: int
    last_data_tick: int
    invalid_samples: int
    saturated_samples: int


class FilterState(NamedTuple):
    """The filter's ring of selected samples and its output."""

    filtered_mps2: float
    buf: tuple[float, ...]
    pos: int
    count: int


class PeakState(NamedTuple):
    """Peak tracking from entry detection: the persistence ring, the held peak, the
    saturation floor, the sensed velocity loss and the spike counter."""

    buf: tuple[float, ...]
    pos: int
    count: int
    held_peak_mps2: float
    peak_tick: int
    sat_floor_mps2: float
    sat_run: int
    sat_run_min_mps2: float
    entry_level_mps2: float
    rise_seen: bool
    excursion_count: int
    velocity_loss_mps: float
    peak_velocity_loss_mps: float
    spikes_rejected: int


class LogicState(NamedTuple):
    """The mode logic's persistence counters and the deploy vote."""

    onset_count: int
    sign_count: int
    fall_count: int
    vote_bits: int


class State(NamedTuple):
    """The whole trigger state: the mode and its latches, then one record per stage."""

    mode: Mode
    tick: int
    inhibited: bool
    deploy_reason: DeployReason
    deploy_tick: int
    arm_tick: int
    entry_tick: int
    faults: int
    frames_rejected: int
    channels: ChannelState
    quality: QualityState
    filter: FilterState
    peak: PeakState
    logic: LogicState


_ZEROS16 = (0.0,) * 16


def initial_channels(params: Params) -> ChannelState:
    """Channels at power-on or arming: in service up to ``n_channels``, nothing counted."""
    return ChannelState(
        last_mps2=(0.0, 0.0, 0.0), same_ticks=(0, 0, 0), disagree_ticks=(0, 0, 0),
        in_service=(params.n_channels > 0, params.n_channels > 1, params.n_channels > 2),
        stale=(False, False, False),
        health=(_unused(0, params), _unused(1, params), _unused(2, params)),
        invalid_count=(0, 0, 0), pair_disagree_ticks=0,
    )


def initial_filter() -> FilterState:
    """An empty filter."""
    return FilterState(filtered_mps2=0.0, buf=_ZEROS16, pos=0, count=0)


def initial_peak(spikes_rejected: int) -> PeakState:
    """Nothing held, nothing tracked; the spike counter (a sensor fact) carried over."""
    return PeakState(
        buf=_ZEROS16, pos=0, count=0, held_peak_mps2=0.0, peak_tick=-1,
        sat_floor_mps2=0.0, sat_run=0, sat_run_min_mps2=0.0, entry_level_mps2=0.0,
        rise_seen=False, excursion_count=0, velocity_loss_mps=0.0, peak_velocity_loss_mps=0.0,
        spikes_rejected=spikes_rejected)


def initial_logic() -> LogicState:
    """No counts, no votes."""
    return LogicState(onset_count=0, sign_count=0, fall_count=0, vote_bits=0)


def initial_state(params: Params) -> State:
    """The power-on state: safe, nothing held."""
    return State(
        mode=Mode.SAFE, tick=-1, inhibited=False, deploy_reason=DeployReason.NONE,
        deploy_tick=-1, arm_tick=-1, entry_tick=-1, faults=0, frames_rejected=0,
        channels=initial_channels(params),
        quality=QualityState(raw_mps2=0.0, sample_ok=False, saturated=False, last_ok_tick=-1,
                             last_data_tick=-1, invalid_samples=0, saturated_samples=0),
        filter=initial_filter(), peak=initial_peak(0), logic=initial_logic(),
    )


def _unused(i: int, params: Params) -> ChannelHealth:
    return ChannelHealth.OK if i < params.n_channels else ChannelHealth.UNUSED


def _bit(event: int) -> int:
    return 1 << event


def _check_transition(source: int, target: int, event: int) -> None:
    code = source * 10000 + target * 100 + event
    for c in _TRANSITION_CODES:
        if c == code:
            return
    raise RuntimeError("flightsw: transition not in the table")


def _raise(ev: int, faults: int, event: int) -> tuple[int, int]:
    """``event`` raised: its bit set in the event mask ``ev`` and, when :data:`EVENTS`
    declares a fault for it, that fault latched in ``faults``."""
    return ev | _bit(event), faults | _FAULT_BITS[_code(event)]


def _latched(faults: int, event: int) -> bool:
    """True when the fault ``event`` latches is already latched (raised once per arming)."""
    return (faults & _FAULT_BITS[_code(event)]) != 0


def _put16(buf: tuple[float, ...], i: int, x: float) -> tuple[float, ...]:
    """``buf`` with element ``i`` replaced (a ring's write; tuples are immutable).

    Compiled, :func:`sim.jit.compile_function` flies its registered stand-in (numba
    slices a tuple only at constant bounds).
    """
    return (*buf[:i], x, *buf[i + 1:])


def _wrap(i: int, length: int) -> int:
    """``i % length`` (Python's, never negative), without the division in the usual
    case: ring indices stay within one turn of [0, length)."""
    if i >= length:
        i -= length
    elif i < 0:
        i += length
    if 0 <= i < length:
        return i
    return i % length  # a length changed under a ring (PARAM_SET while safe)


def _recent(buf: tuple[float, ...], pos: int, length: int, back: int) -> float:
    """The sample ``back`` places before the newest in a ring of ``length``."""
    return buf[_wrap(pos - 1 - back, length)]


def _window_mean(buf: tuple[float, ...], pos: int, count: int, length: int) -> float:
    total = 0.0
    for j in range(count):
        total += _recent(buf, pos, length, j)
    return total / count


def _window_min(buf: tuple[float, ...], pos: int, count: int, length: int) -> float:
    low = _recent(buf, pos, length, 0)
    for j in range(1, count):
        low = min(low, _recent(buf, pos, length, j))
    return low


def _window_median(buf: tuple[float, ...], pos: int, count: int, length: int) -> float:
    """Median of the newest ``count`` samples by rank counting (no sort, no list)."""
    lo_rank = (count - 1) // 2
    hi_rank = count // 2
    lo_val = 0.0
    hi_val = 0.0
    for a in range(count):
        xa = _recent(buf, pos, length, a)
        less = 0
        equal = 0
        for b in range(count):
            xb = _recent(buf, pos, length, b)
            if xb < xa:
                less += 1
            elif xb == xa:
                equal += 1
        if less <= lo_rank < less + equal:
            lo_val = xa
        if less <= hi_rank < less + equal:
            hi_val = xa
    return 0.5 * (lo_val + hi_val)


def _popcount(bits: int) -> int:
    n = 0
    while bits:
        n += bits & 1
        bits >>= 1
    return n


def _mid_value(a: float, b: float, c: float) -> float:
    return max(min(a, b), min(max(a, b), c))


def _sample_usable(x: float, valid: bool, params: Params) -> bool:
    """Finite, flagged valid by the sensor, and inside the plausible range."""
    return valid and math.isfinite(x) and params.valid_min_mps2 <= x <= params.valid_max_mps2


def persistence(count: int, active: bool, reset: bool = True) -> int:
    """A persistence counter (PX4's hysteresis idea): consecutive ticks ``active`` has held.

    An inactive tick resets the count when ``reset`` and holds it otherwise (a
    tick without data neither confirms nor breaks a run).
    """
    if active:
        return count + 1
    if reset:
        return 0
    return count


class ChannelCheck(NamedTuple):
    """What the channel checks found in one tick's samples (channel i in item i)."""

    ok: tuple[bool, bool, bool]
    saturated: tuple[bool, bool, bool]
    same_ticks: tuple[int, int, int]
    last_mps2: tuple[float, float, float]
    stale: tuple[bool, bool, bool]
    use: tuple[bool, bool, bool]
    n_use: int
    any_saturated: bool


def _read_channel(x: float, valid: bool, saturated: bool, same_ticks: int, last_mps2: float,
                  params: Params) -> tuple[bool, bool, int, float]:
    """One channel's sample: usable, saturated, its repeat count and last usable value."""
    ok = _sample_usable(x, valid, params)
    # a repeated value counts toward "stuck"; an invalid sample leaves the count alone
    same = persistence(same_ticks, ok and x == last_mps2, ok)
    return ok, ok and saturated, same, x if ok else last_mps2


def check_channels(ch: ChannelState, inputs: Inputs, faults: int,
                   params: Params) -> tuple[ChannelCheck, int, int]:
    """Stage 1, channel checks: usable, saturated, repeating, stale; which to use.

    Returns the check, this stage's event bits and the fault mask.
    """
    ev = 0
    x0, x1, x2 = inputs.accel_mps2
    ok0, sat0, same0, last0 = _read_channel(x0, inputs.valid[0], inputs.saturated[0],
                                            ch.same_ticks[0], ch.last_mps2[0], params)
    ok1, sat1, same1, last1 = _read_channel(x1, inputs.valid[1], inputs.saturated[1],
                                            ch.same_ticks[1], ch.last_mps2[1], params)
    ok2, sat2, same2, last2 = _read_channel(x2, inputs.valid[2], inputs.saturated[2],
                                            ch.same_ticks[2], ch.last_mps2[2], params)
    srv0, srv1, srv2 = ch.in_service
    k = params.stuck_ticks
    moving0 = srv0 and ok0 and same0 < k
    moving1 = srv1 and ok1 and same1 < k
    moving2 = srv2 and ok2 and same2 < k
    # stuck: repeating one value while another channel in service moves
    stale0 = srv0 and ok0 and same0 >= k and (moving1 or moving2)
    stale1 = srv1 and ok1 and same1 >= k and (moving0 or moving2)
    stale2 = srv2 and ok2 and same2 >= k and (moving0 or moving1)
    if (stale0 and not ch.stale[0]) or (stale1 and not ch.stale[1]) or (
            stale2 and not ch.stale[2]):
        ev, faults = _raise(ev, faults, EventId.CHANNEL_STALE)
    if (ch.stale[0] and not stale0 and ok0) or (ch.stale[1] and not stale1 and ok1) or (
            ch.stale[2] and not stale2 and ok2):
        ev, faults = _raise(ev, faults, EventId.CHANNEL_RECOVERED)
    use0 = srv0 and ok0 and not sat0 and not stale0
    use1 = srv1 and ok1 and not sat1 and not stale1
    use2 = srv2 and ok2 and not sat2 and not stale2
    n_use = int(use0) + int(use1) + int(use2)
    any_sat = (srv0 and sat0) or (srv1 and sat1) or (srv2 and sat2)
    check = ChannelCheck(
        ok=(ok0, ok1, ok2), saturated=(sat0, sat1, sat2), same_ticks=(same0, same1, same2),
        last_mps2=(last0, last1, last2), stale=(stale0, stale1, stale2),
        use=(use0, use1, use2), n_use=n_use, any_saturated=any_sat)
    return check, ev, faults


def _vote_channel(i: int, in_service: bool, disagree_ticks: int, voting: bool, ok: bool,
                  saturated: bool, stale: bool, invalid_count: int,
                  params: Params) -> tuple[bool, bool, ChannelHealth, int]:
    """Channel ``i`` after the vote: still in service, voted out this tick, its health
    and its count of invalid samples."""
    out = voting and disagree_ticks >= params.disagree_ticks
    in_service_now = in_service and not out
    health = _health(i, params, in_service_now, ok, saturated, stale)
    return (in_service_now, out and in_service, health,
            invalid_count + int(not ok and i < params.n_channels))


def select_and_vote(ch: ChannelState, check: ChannelCheck, inputs: Inputs, deployed: bool,
                    faults: int, params: Params) -> tuple[ChannelState, float, int, int]:
    """Stage 2, selection and vote: mid-value of three, mean of two, or the one; vote
    out a channel that disagrees for ``disagree_ticks`` (latched until arming, frozen
    once deployed).

    Returns the channels, the selected value (m/s^2), event bits and the fault mask.
    """
    ev = 0
    x0, x1, x2 = inputs.accel_mps2
    use0, use1, _ = check.use
    n_use = check.n_use
    selected = 0.0
    if n_use == 3:
        selected = _mid_value(x0, x1, x2)
    elif n_use == 2:
        if use0 and use1:
            selected = 0.5 * (x0 + x1)
        elif use0:
            selected = 0.5 * (x0 + x2)
        else:
            selected = 0.5 * (x1 + x2)
    elif n_use == 1:
        selected = x0 if use0 else (x1 if use1 else x2)

    dis0, dis1, dis2 = ch.disagree_ticks
    pair = ch.pair_disagree_ticks
    srv0, srv1, srv2 = ch.in_service
    if not deployed:
        tol = max(params.disagree_abs_mps2, params.disagree_fraction * abs(selected))
        if n_use == 3:
            dis0 = persistence(dis0, abs(x0 - selected) > tol)
            dis1 = persistence(dis1, abs(x1 - selected) > tol)
            dis2 = persistence(dis2, abs(x2 - selected) > tol)
            pair = 0
        elif n_use == 2:
            a = x0 if use0 else x1
            b = x2 if not (use0 and use1) else x1
            pair = persistence(pair, abs(a - b) > tol)
            if pair == params.disagree_ticks:
                ev, faults = _raise(ev, faults, EventId.CHANNEL_PAIR_DISAGREE)
    voting = not deployed
    ok0, ok1, ok2 = check.ok
    sat0, sat1, sat2 = check.saturated
    stale0, stale1, stale2 = check.stale
    inv0, inv1, inv2 = ch.invalid_count
    srv0, out0, health0, invalid0 = _vote_channel(0, srv0, dis0, voting, ok0, sat0, stale0,
                                                  inv0, params)
    srv1, out1, health1, invalid1 = _vote_channel(1, srv1, dis1, voting, ok1, sat1, stale1,
                                                  inv1, params)
    srv2, out2, health2, invalid2 = _vote_channel(2, srv2, dis2, voting, ok2, sat2, stale2,
                                                  inv2, params)
    if out0 or out1 or out2:
        ev, faults = _raise(ev, faults, EventId.CHANNEL_VOTED_OUT)
    channels = ChannelState(
        last_mps2=check.last_mps2, same_ticks=check.same_ticks,
        disagree_ticks=(dis0, dis1, dis2), in_service=(srv0, srv1, srv2),
        stale=check.stale, health=(health0, health1, health2),
        invalid_count=(invalid0, invalid1, invalid2), pair_disagree_ticks=pair)
    return channels, selected, ev, faults


def _full_scale_low(low: float, x: float, counts: bool) -> float:
    """``low`` lowered to a saturated channel's reading ``x`` when that channel ``counts``
    (in service and saturated)."""
    return min(low, x) if counts else low


def assess_quality(q: QualityState, prev_tick: int, tick: int, check: ChannelCheck,
                   channels: ChannelState, inputs: Inputs, selected: float, faults: int,
                   params: Params) -> tuple[QualityState, float, int, int]:
    """Stage 3, data quality: the tick's reading, its counters and their edges, and the
    saturation lower bound (the smallest full-scale reading of a saturated channel in
    service).

    Returns the quality record, that bound (m/s^2; 0 unless saturated), event bits
    and the fault mask.
    """
    ev = 0
    n_use = check.n_use
    any_sat = check.any_saturated
    sample_ok = n_use > 0 and not any_sat
    no_data = n_use == 0 and not any_sat
    had_data = q.sample_ok or q.saturated
    invalid_samples = q.invalid_samples + int(no_data)
    saturated_samples = q.saturated_samples + int(any_sat)
    if no_data and (had_data or prev_tick < 0):
        ev, faults = _raise(ev, faults, EventId.DATA_INVALID)
    if not no_data and not had_data and prev_tick >= 0:
        ev, faults = _raise(ev, faults, EventId.DATA_RESUMED)
    if any_sat and not q.saturated:
        ev, faults = _raise(ev, faults, EventId.SATURATION_START)
    if q.saturated and not any_sat:
        ev, faults = _raise(ev, faults, EventId.SATURATION_END)

    raw = selected if sample_ok else q.raw_mps2
    sat_value = 0.0
    if any_sat:
        x0, x1, x2 = inputs.accel_mps2
        srv0, srv1, srv2 = channels.in_service
        sat0, sat1, sat2 = check.saturated
        sat_value = _full_scale_low(params.valid_max_mps2, x0, srv0 and sat0)
        sat_value = _full_scale_low(sat_value, x1, srv1 and sat1)
        sat_value = _full_scale_low(sat_value, x2, srv2 and sat2)
    last_ok_tick = tick if sample_ok else q.last_ok_tick
    last_data_tick = tick if sample_ok or any_sat else q.last_data_tick
    quality = QualityState(
        raw_mps2=raw, sample_ok=sample_ok, saturated=any_sat, last_ok_tick=last_ok_tick,
        last_data_tick=last_data_tick, invalid_samples=invalid_samples,
        saturated_samples=saturated_samples)
    return quality, sat_value, ev, faults


def run_filter(f: FilterState, active: bool, sample_ok: bool, selected: float, tick: int,
               last_ok_tick: int, params: Params) -> FilterState:
    """Stage 4, the filter (armed modes only: pre-arm history never enters it).

    ``last_ok_tick`` is the previous tick with a usable sample; after a gap longer
    than the window the filter restarts, so no decision mixes old and new data.
    """
    filtered = f.filtered_mps2
    fbuf = f.buf
    fpos = f.pos
    fcount = f.count
    if active and sample_ok:
        flen = params.filter_length
        if last_ok_tick < 0 or tick - last_ok_tick > flen:
            fcount = 0
        # the first sample since arming or a restart seeds the first-order filter (not
        # ``fcount == 1`` after the update: with a window of one that held every tick)
        first = fcount == 0
        fbuf = _put16(fbuf, fpos, selected)
        fpos = _wrap(fpos + 1, flen)
        fcount = min(fcount + 1, flen)
        kind = params.filter_kind
        if kind == FilterKind.BOXCAR:
            filtered = _window_mean(fbuf, fpos, fcount, flen)
        elif kind == FilterKind.MEDIAN:
            filtered = _window_median(fbuf, fpos, fcount, flen)
        elif kind == FilterKind.FIRST_ORDER:
            if first:
                filtered = selected
            else:
                filtered = filtered + params.filter_alpha * (selected - filtered)
        else:
            filtered = selected
    return FilterState(filtered_mps2=filtered, buf=fbuf, pos=fpos, count=fcount)


def track_peak(pk: PeakState, mode: Mode, tick: int, entry_tick: int, last_data_tick: int,
               selected: float, filtered: float, sample_ok: bool, any_sat: bool,
               sat_value: float, faults: int, params: Params) -> tuple[PeakState, int, int]:
    """Stage 5, peak tracking (entry detected and peak passed): the sensed velocity loss,
    the held peak (running maximum of the minimum over the persistence window), spikes
    above it, and the saturation floor.

    ``last_data_tick`` is the previous tick with data. Returns the peak record,
    event bits and the fault mask.
    """
    ev = 0
    pbuf = pk.buf
    ppos = pk.pos
    pcount = pk.count
    held = pk.held_peak_mps2
    peak_tick = pk.peak_tick
    sat_floor = pk.sat_floor_mps2
    # only a valid unsaturated sample ends a saturation run; a gap in the data does not
    sat_run = persistence(pk.sat_run, any_sat, sample_ok)
    sat_run_min = pk.sat_run_min_mps2
    if any_sat:
        sat_run_min = min(sat_run_min, sat_value) if pk.sat_run > 0 else sat_value
    elif sample_ok:
        sat_run_min = 0.0
    rise_seen = pk.rise_seen
    excursion = pk.excursion_count
    dv = pk.velocity_loss_mps
    dv_peak = pk.peak_velocity_loss_mps
    spikes = pk.spikes_rejected
    tracking = mode == Mode.ENTRY_DETECTED or mode == Mode.PEAK_PASSED
    if tracking:
        # sensed velocity loss since entry detection (a saturated tick adds its lower
        # bound); each sample covers the ticks since the last one that had data
        if sample_ok or any_sat:
            value = selected if sample_ok else sat_value
            since = tick - max(last_data_tick, entry_tick)
            dv = dv + value * since * params.sample_period_s
        if sample_ok:
            pbuf = _put16(pbuf, ppos, filtered)
            ppos = _wrap(ppos + 1, params.peak_persistence_ticks)
            pcount = min(pcount + 1, params.peak_persistence_ticks)
            if pcount == params.peak_persistence_ticks:
                sustained = _window_min(pbuf, ppos, pcount, params.peak_persistence_ticks)
                if sustained > held:
                    held = sustained
                    peak_tick = tick
                    dv_peak = dv
            # a raw excursion above the held peak that ends before the persistence
            # window (the filter may hide a short one; the event should not). Measured
            # against the peak held before this sample: one that lasts the window raises
            # the held peak on its last sample, and is then a new peak, not a spike
            if mode == Mode.PEAK_PASSED:
                above = selected > max(pk.held_peak_mps2, sat_floor) * (
                    1.0 + params.peak_hysteresis_fraction)
                if not above and 0 < excursion < params.peak_persistence_ticks:
                    ev, faults = _raise(ev, faults, EventId.SPIKE_REJECTED)
                    spikes += 1
                excursion = persistence(excursion, above)
        elif any_sat:
            pcount = 0  # the persistence window restarts after saturation
        if any_sat and sat_run >= params.peak_persistence_ticks and sat_run_min > sat_floor:
            sat_floor = sat_run_min
            if sat_floor > held and not _latched(faults, EventId.PEAK_FROM_SATURATION):
                ev, faults = _raise(ev, faults, EventId.PEAK_FROM_SATURATION)
    if tracking and max(held, sat_floor) > pk.entry_level_mps2 * (
            1.0 + params.rise_margin_fraction):
        rise_seen = True
    peak = PeakState(
        buf=pbuf, pos=ppos, count=pcount, held_peak_mps2=held, peak_tick=peak_tick,
        sat_floor_mps2=sat_floor, sat_run=sat_run, sat_run_min_mps2=sat_run_min,
        entry_level_mps2=pk.entry_level_mps2, rise_seen=rise_seen, excursion_count=excursion,
        velocity_loss_mps=dv, peak_velocity_loss_mps=dv_peak, spikes_rejected=spikes)
    return peak, ev, faults


def restart_peak(pk: PeakState, tick: int, filtered: float) -> PeakState:
    """Stage 5's restart at entry detection: nothing held, the entry level ``filtered``
    (m/s^2) recorded; the saturation run, the excursion and the spike counter (sensor
    facts) carried over. The ring's old values are past its count."""
    return PeakState(
        buf=pk.buf, pos=0, count=0, held_peak_mps2=0.0, peak_tick=tick,
        sat_floor_mps2=0.0, sat_run=pk.sat_run, sat_run_min_mps2=pk.sat_run_min_mps2,
        entry_level_mps2=filtered, rise_seen=False, excursion_count=pk.excursion_count,
        velocity_loss_mps=0.0, peak_velocity_loss_mps=0.0, spikes_rejected=pk.spikes_rejected)


class ModeDecision(NamedTuple):
    """What the mode logic decided this tick."""

    mode: Mode
    event: int
    deploy_reason: DeployReason
    entry_tick: int


def _arm_timeout_expired(tick: int, arm_tick: int, params: Params) -> bool:
    """``arm_timeout`` has passed since arming (entry never detected)."""
    return tick - arm_tick >= params.arm_timeout_ticks


def _backup_expired(tick: int, entry_tick: int, params: Params) -> bool:
    """``backup_delay`` has passed since entry detection."""
    return tick - entry_tick >= params.backup_delay_ticks


def _peak_timer_expired(mode: Mode, tick: int, peak_tick: int, params: Params) -> bool:
    """With ``backup_kind`` peak_timer: the peak has passed and ``backup_after_peak`` has
    passed since the held peak's tick."""
    return (params.backup_kind == BackupKind.PEAK_TIMER and mode == Mode.PEAK_PASSED
            and tick - peak_tick >= params.backup_after_peak_ticks)


def _velocity_loss_reached(velocity_loss_mps: float, params: Params) -> bool:
    """With ``backup_kind`` sensed_velocity: the sensed velocity loss since entry detection
    (m/s) has reached ``backup_velocity_loss_fraction`` x V_E."""
    return (params.backup_kind == BackupKind.SENSED_VELOCITY
            and velocity_loss_mps >= params.backup_velocity_loss_mps)


def _onset_confirmed(onset_count: int, params: Params) -> bool:
    """The filtered deceleration has stayed above the onset threshold for ``onset_time``."""
    return onset_count >= params.onset_ticks


def _sign_inverted(sign_count: int, params: Params) -> bool:
    """The filtered reading has stayed below minus the onset threshold for ``onset_time``."""
    return sign_count >= params.onset_ticks


def _fall_confirmed(fall_count: int, params: Params) -> bool:
    """The filtered deceleration has stayed below the peak's hysteresis band for
    ``peak_confirm_time``."""
    return fall_count >= params.peak_confirm_ticks


def _peak_plausible(peak: float, params: Params) -> bool:
    """The held peak (m/s^2) is at least the plausible minimum ``min_peak``."""
    return peak >= params.min_peak_mps2


def _below_threshold(filtered: float, peak: float, params: Params) -> bool:
    """The ratio condition: filtered <= deploy_ratio (1 - aoa_bias) peak (second note Eq 7)."""
    return filtered <= params.deploy_threshold_factor * peak


def _vote_met(vote_bits: int, params: Params) -> bool:
    """At least M of the last N ratio tests passed."""
    return _popcount(vote_bits) >= params.deploy_vote_m


def _outside_time_window(peak_tick: int, entry_tick: int, params: Params) -> bool:
    """The held peak came earlier or later after entry detection than the window allows."""
    after = peak_tick - entry_tick
    return after < params.peak_window_min_ticks or after > params.peak_window_max_ticks


def _outside_velocity_window(velocity_loss_mps: float, params: Params) -> bool:
    """The sensed velocity loss to the peak (m/s) is outside its expected window."""
    return (velocity_loss_mps < params.peak_velocity_loss_min_mps
            or velocity_loss_mps > params.peak_velocity_loss_max_mps)


def decide_mode(state: State, tick: int, logic: LogicState, pk: PeakState, filtered: float,
                sample_ok: bool, any_sat: bool, faults: int,
                params: Params) -> tuple[ModeDecision, LogicState, int, int]:
    """Stage 6, mode logic: arm timeout, entry detection, the backups (sensed velocity,
    then the timers: :class:`flightsw.parameters.BackupKind`), peak passed with
    its plausibility and window checks, and the M-of-N ratio vote. Each guard is a named
    predicate; an entry detected restarts peak tracking in :func:`step`
    (:func:`restart_peak`).

    Returns the decision, the logic record, event bits (the transition's own event is
    in the decision) and the fault mask.
    """
    ev = 0
    mode = state.mode
    onset_count = logic.onset_count
    sign_count = logic.sign_count
    fall_count = logic.fall_count
    vote_bits = logic.vote_bits
    entry_tick = state.entry_tick
    reason = state.deploy_reason
    new_mode = mode
    event = 0
    automatic_ok = not state.inhibited and not any_sat
    tracking = mode == Mode.ENTRY_DETECTED or mode == Mode.PEAK_PASSED
    peak = max(pk.held_peak_mps2, pk.sat_floor_mps2)
    if mode == Mode.ARMED:
        if automatic_ok and _arm_timeout_expired(tick, state.arm_tick, params):
            new_mode = Mode.DEPLOY_COMMANDED
            event = EventId.DEPLOY_ARM_TIMEOUT
            reason = DeployReason.ARM_TIMEOUT
        elif sample_ok:
            onset_count = persistence(onset_count, filtered > params.onset_threshold_mps2)
            sign_count = persistence(sign_count, filtered < -params.onset_threshold_mps2)
            if _sign_inverted(sign_count, params) and not _latched(faults, EventId.SIGN_FAULT):
                ev, faults = _raise(ev, faults, EventId.SIGN_FAULT)
            if _onset_confirmed(onset_count, params):
                new_mode = Mode.ENTRY_DETECTED
                event = EventId.ENTRY_DETECTED
                entry_tick = tick
    elif tracking and automatic_ok and _velocity_loss_reached(pk.velocity_loss_mps, params):
        new_mode = Mode.DEPLOY_COMMANDED
        event = EventId.DEPLOY_BACKUP_VELOCITY
        reason = DeployReason.BACKUP_VELOCITY
    elif tracking and automatic_ok and (_backup_expired(tick, entry_tick, params)
                                        or _peak_timer_expired(mode, tick, pk.peak_tick, params)):
        new_mode = Mode.DEPLOY_COMMANDED
        event = EventId.DEPLOY_BACKUP_TIMER
        reason = DeployReason.BACKUP_TIMER
    elif mode == Mode.ENTRY_DETECTED and sample_ok:
        fall_count = persistence(fall_count,
                                 filtered < peak * (1.0 - params.peak_hysteresis_fraction))
        if _fall_confirmed(fall_count, params):
            if _peak_plausible(peak, params):
                new_mode = Mode.PEAK_PASSED
                event = EventId.PEAK_PASSED
                fall_count = 0
                vote_bits = 0
                if _outside_time_window(pk.peak_tick, entry_tick, params):
                    ev, faults = _raise(ev, faults, EventId.PEAK_OUTSIDE_TIME_WINDOW)
                if _outside_velocity_window(pk.peak_velocity_loss_mps, params):
                    ev, faults = _raise(ev, faults, EventId.PEAK_OUTSIDE_VELOCITY_WINDOW)
                if not pk.rise_seen:
                    ev, faults = _raise(ev, faults, EventId.LATE_ARM_NO_RISE)
            elif not _latched(faults, EventId.PEAK_IMPLAUSIBLE):
                ev, faults = _raise(ev, faults, EventId.PEAK_IMPLAUSIBLE)
    elif mode == Mode.PEAK_PASSED and sample_ok:
        mask = (1 << params.deploy_vote_n) - 1
        vote_bits = ((vote_bits << 1) | int(_below_threshold(filtered, peak, params))) & mask
        if automatic_ok and pk.rise_seen and _vote_met(vote_bits, params):
            new_mode = Mode.DEPLOY_COMMANDED
            event = EventId.DEPLOY_RATIO
            reason = DeployReason.RATIO
    decision = ModeDecision(mode=new_mode, event=event, deploy_reason=reason,
                            entry_tick=entry_tick)
    logic = LogicState(onset_count=onset_count, sign_count=sign_count, fall_count=fall_count,
                       vote_bits=vote_bits)
    return decision, logic, ev, faults


def step(state: State, inputs: Inputs, params: Params) -> tuple[State, Outputs]:
    """Advance the trigger by one sample tick: the six stages in order.

    1. :func:`check_channels`, 2. :func:`select_and_vote`, 3. :func:`assess_quality`,
    4. :func:`run_filter`, 5. :func:`track_peak`, 6. :func:`decide_mode`; each
    reads its own record of ``state`` and returns the new one with its event bits
    and the fault mask.

    Parameters
    ----------
    state : State
        State after the previous tick.
    inputs : Inputs
        This tick's samples (m/s^2, positive decelerating) and sensor flags.
    params : Params
        From :func:`flightsw.parameters.build_params`.

    Returns
    -------
    (State, Outputs)
        Bad samples never raise: they become flags, counters and events. A
        frame whose tick does not increase is ignored (counted, one event).
    """
    if inputs.tick <= state.tick:
        rejected = state.frames_rejected + 1
        same = State(
            mode=state.mode, tick=state.tick, inhibited=state.inhibited,
            deploy_reason=state.deploy_reason, deploy_tick=state.deploy_tick,
            arm_tick=state.arm_tick, entry_tick=state.entry_tick, faults=state.faults,
            frames_rejected=rejected, channels=state.channels, quality=state.quality,
            filter=state.filter, peak=state.peak, logic=state.logic)
        return same, Outputs(state.mode == Mode.DEPLOY_COMMANDED, state.deploy_reason,
                             state.mode, _bit(EventId.FRAME_OUT_OF_ORDER))
    tick = inputs.tick
    mode = state.mode
    deployed = mode == Mode.DEPLOY_COMMANDED
    check, ev1, faults = check_channels(state.channels, inputs, state.faults, params)
    channels, selected, ev2, faults = select_and_vote(state.channels, check, inputs, deployed,
                                                      faults, params)
    quality, sat_value, ev3, faults = assess_quality(state.quality, state.tick, tick, check,
                                                     channels, inputs, selected, faults, params)
    sample_ok = quality.sample_ok
    any_sat = quality.saturated
    active = mode == Mode.ARMED or mode == Mode.ENTRY_DETECTED or mode == Mode.PEAK_PASSED
    filt = run_filter(state.filter, active, sample_ok, selected, tick,
                      state.quality.last_ok_tick, params)
    peak, ev5, faults = track_peak(state.peak, mode, tick, state.entry_tick,
                                   state.quality.last_data_tick, selected, filt.filtered_mps2,
                                   sample_ok, any_sat, sat_value, faults, params)
    decision, logic, ev6, faults = decide_mode(state, tick, state.logic, peak,
                                               filt.filtered_mps2, sample_ok, any_sat, faults,
                                               params)
    if decision.event == EventId.ENTRY_DETECTED:
        peak = restart_peak(peak, tick, filt.filtered_mps2)
    ev = ev1 | ev2 | ev3 | ev5 | ev6
    new_mode = decision.mode
    deploy_tick = state.deploy_tick
    if decision.event != 0:
        _check_transition(mode, new_mode, decision.event)
        ev |= _bit(decision.event)
        if new_mode == Mode.DEPLOY_COMMANDED:
            deploy_tick = tick
    new = State(
        mode=new_mode, tick=tick, inhibited=state.inhibited,
        deploy_reason=decision.deploy_reason, deploy_tick=deploy_tick, arm_tick=state.arm_tick,
        entry_tick=decision.entry_tick, faults=faults, frames_rejected=state.frames_rejected,
        channels=channels, quality=quality, filter=filt, peak=peak, logic=logic)
    return new, Outputs(new_mode == Mode.DEPLOY_COMMANDED, decision.deploy_reason, new_mode, ev)


def _health(i: int, params: Params, in_service: bool, ok: bool, sat: bool,
            stale: bool) -> ChannelHealth:
    if i >= params.n_channels:
        return ChannelHealth.UNUSED
    if not in_service:
        return ChannelHealth.VOTED_OUT
    if not ok:
        return ChannelHealth.INVALID
    if sat:
        return ChannelHealth.SATURATED
    if stale:
        return ChannelHealth.STALE
    return ChannelHealth.OK


def _rejected(state: State, cmd: int, result: CommandResult) -> tuple[State, CommandResponse]:
    """A refused command: the state unchanged, COMMAND_REJECTED raised."""
    return state, CommandResponse(cmd, False, result, _bit(EventId.COMMAND_REJECTED))


def _commanded(state: State, cmd: int, mode: Mode, inhibited: bool, reason: DeployReason,
               deploy_tick: int, event: int) -> tuple[State, CommandResponse]:
    """An accepted command that keeps every stage's record: the new mode, inhibit flag
    and deploy latch, and its one event."""
    new = State(
        mode=mode, tick=state.tick, inhibited=inhibited, deploy_reason=reason,
        deploy_tick=deploy_tick, arm_tick=state.arm_tick, entry_tick=state.entry_tick,
        faults=state.faults, frames_rejected=state.frames_rejected, channels=state.channels,
        quality=state.quality, filter=state.filter, peak=state.peak, logic=state.logic)
    return new, CommandResponse(cmd, True, CommandResult.ACCEPTED, _bit(event))


def _in_armed_mode(mode: Mode) -> bool:
    """Armed, entry detected or peak passed: the modes a disarm or a forced deploy leaves."""
    return mode == Mode.ARMED or mode == Mode.ENTRY_DETECTED or mode == Mode.PEAK_PASSED


def _arm(state: State, command: Command, params: Params) -> tuple[State, CommandResponse]:
    """ARM (safe only): clears all history and latches.

    Sensor facts (last value, repeat counts, invalid counters; whether the last tick had
    data) survive arming; decisions and latches (votes, filter, peak, faults) do not, so
    pre-arm data cannot count toward any later decision and voted-out channels return.
    """
    cmd = command.command
    if state.mode != Mode.SAFE:
        return _rejected(state, cmd, CommandResult.REJECTED_MODE)
    _check_transition(state.mode, Mode.ARMED, EventId.ARMED)
    ch = state.channels
    fresh = initial_channels(params)
    channels = ChannelState(
        last_mps2=ch.last_mps2, same_ticks=ch.same_ticks, disagree_ticks=(0, 0, 0),
        in_service=fresh.in_service, stale=(False, False, False), health=fresh.health,
        invalid_count=ch.invalid_count, pair_disagree_ticks=0)
    q = state.quality
    quality = QualityState(
        raw_mps2=0.0, sample_ok=q.sample_ok, saturated=q.saturated, last_ok_tick=-1,
        last_data_tick=-1, invalid_samples=q.invalid_samples,
        saturated_samples=q.saturated_samples)
    armed = State(
        mode=Mode.ARMED, tick=state.tick, inhibited=state.inhibited,
        deploy_reason=DeployReason.NONE, deploy_tick=-1, arm_tick=command.tick,
        entry_tick=-1, faults=0, frames_rejected=state.frames_rejected, channels=channels,
        quality=quality, filter=initial_filter(),
        peak=initial_peak(state.peak.spikes_rejected), logic=initial_logic())
    return armed, CommandResponse(cmd, True, CommandResult.ACCEPTED, _bit(EventId.ARMED))


def _disarm(state: State, command: Command) -> tuple[State, CommandResponse]:
    """DISARM (armed, entry detected or peak passed): back to safe."""
    if not _in_armed_mode(state.mode):
        return _rejected(state, command.command, CommandResult.REJECTED_MODE)
    _check_transition(state.mode, Mode.SAFE, EventId.DISARMED)
    return _commanded(state, command.command, Mode.SAFE, state.inhibited, state.deploy_reason,
                      state.deploy_tick, EventId.DISARMED)


def _force_deploy(state: State, command: Command) -> tuple[State, CommandResponse]:
    """FORCE_DEPLOY (armed modes, not inhibited): deploy now, latched."""
    if not _in_armed_mode(state.mode):
        return _rejected(state, command.command, CommandResult.REJECTED_MODE)
    if state.inhibited:
        return _rejected(state, command.command, CommandResult.REJECTED_INHIBITED)
    _check_transition(state.mode, Mode.DEPLOY_COMMANDED, EventId.DEPLOY_FORCED)
    return _commanded(state, command.command, Mode.DEPLOY_COMMANDED, state.inhibited,
                      DeployReason.FORCED, command.tick, EventId.DEPLOY_FORCED)


def _inhibit(state: State, command: Command) -> tuple[State, CommandResponse]:
    """INHIBIT (not once deployed): block every deploy. Only ARM re-arms: accepted while
    armed, the mode keeps its arm time, latches and votes."""
    if state.mode == Mode.DEPLOY_COMMANDED:
        return _rejected(state, command.command, CommandResult.REJECTED_MODE)
    if state.inhibited:
        return _rejected(state, command.command, CommandResult.REJECTED_NO_CHANGE)
    return _commanded(state, command.command, state.mode, True, state.deploy_reason,
                      state.deploy_tick, EventId.INHIBITED)


def _release_inhibit(state: State, command: Command) -> tuple[State, CommandResponse]:
    """RELEASE_INHIBIT: allow deploys again."""
    if not state.inhibited:
        return _rejected(state, command.command, CommandResult.REJECTED_NO_CHANGE)
    return _commanded(state, command.command, state.mode, False, state.deploy_reason,
                      state.deploy_tick, EventId.INHIBIT_RELEASED)


def handle_command(state: State, command: Command,
                   params: Params) -> tuple[State, CommandResponse]:
    """Apply a ground command (pure): accept or reject, never raise; one handler per
    :class:`CommandId`.

    * ARM (safe only): clears all history and latches (:func:`_arm`).
    * DISARM (armed, entry detected or peak passed): back to safe.
    * FORCE_DEPLOY (armed modes, not inhibited): deploy now, latched.
    * INHIBIT / RELEASE_INHIBIT: block or allow every deploy (not once deployed).

    Parameters
    ----------
    state : State
        Current state.
    command : Command
        ``tick`` (time of the command) and ``command`` (a :class:`CommandId`).
    params : Params
        Parameters.
    """
    cmd = command.command
    if cmd == CommandId.ARM:
        return _arm(state, command, params)
    if cmd == CommandId.DISARM:
        return _disarm(state, command)
    if cmd == CommandId.FORCE_DEPLOY:
        return _force_deploy(state, command)
    if cmd == CommandId.INHIBIT:
        return _inhibit(state, command)
    if cmd == CommandId.RELEASE_INHIBIT:
        return _release_inhibit(state, command)
    return _rejected(state, cmd, CommandResult.REJECTED_UNKNOWN)


class Telemetry(NamedTuple):
    """The telemetry frame (derived from the state; also the event format fields)."""

    tick: int
    mode: int
    deploy: bool
    deploy_reason: int
    inhibited: bool
    raw_mps2: float
    filtered_mps2: float
    peak_mps2: float
    peak_tick: int
    ratio: float
    threshold_mps2: float
    vote_count: int
    fall_count: int
    onset_count: int
    channel_health: tuple[int, int, int]
    channels_in_service: int
    invalid_samples: int
    saturated_samples: int
    spikes_rejected: int
    frames_rejected: int
    ticks_since_entry: int
    peak_ticks_after_entry: int
    peak_velocity_loss_mps: float
    faults: int


def _code(member: int) -> int:
    """The integer value of an IntEnum member (``int()`` of one does not compile in numba)."""
    return member + 0


def telemetry(state: State, params: Params) -> Telemetry:
    """The telemetry frame of a state."""
    # positional construction with precomputed values: numba compiles neither
    # keyword calls holding conditional expressions nor NamedTuple._replace
    pk = state.peak
    peak = max(pk.held_peak_mps2, pk.sat_floor_mps2)
    entered = state.entry_tick >= 0
    filtered = state.filter.filtered_mps2
    ratio = filtered / peak if peak > 0.0 else 0.0
    in_service = int(state.channels.in_service[0]) + int(state.channels.in_service[1]) + int(
        state.channels.in_service[2])
    since_entry = state.tick - state.entry_tick if entered else -1
    peak_after_entry = pk.peak_tick - state.entry_tick if entered else -1
    q = state.quality
    logic = state.logic
    return Telemetry(
        state.tick, _code(state.mode), state.mode == Mode.DEPLOY_COMMANDED,
        _code(state.deploy_reason), state.inhibited, q.raw_mps2, filtered,
        peak, pk.peak_tick, ratio, params.deploy_threshold_factor * peak,
        _popcount(logic.vote_bits), logic.fall_count, logic.onset_count,
        state.channels.health, in_service, q.invalid_samples, q.saturated_samples,
        pk.spikes_rejected, state.frames_rejected, since_entry, peak_after_entry,
        pk.peak_velocity_loss_mps, state.faults,
    )


class Readout(NamedTuple):
    """What the trigger shows each tick's history row (m/s^2): the names the flight's
    history columns carry."""

    reading_mps2: float
    filtered_mps2: float
    peak_mps2: float
    threshold_mps2: float
    mode: int


def readout(state: State, params: Params) -> Readout:
    """The readout of a state (its :func:`telemetry` frame's reading, filtered value,
    held peak, deploy threshold and mode)."""
    return readout_of(telemetry(state, params))


def readout_of(tel: Telemetry) -> Readout:
    """The readout of a telemetry frame (any core's: ``flightsw/c`` gives the same frame)."""
    return Readout(reading_mps2=tel.raw_mps2, filtered_mps2=tel.filtered_mps2,
                   peak_mps2=tel.peak_mps2, threshold_mps2=tel.threshold_mps2, mode=tel.mode)


class Summary(NamedTuple):
    """The trigger at the end of a flight: why it deployed, its mode, the faults it
    latched and what it counted (its part of a flight's outcome, by the outcome's names)."""

    deploy_reason: int
    final_mode: int
    faults: int
    invalid_samples: int
    saturated_samples: int
    spikes_rejected: int
    frames_rejected: int


def summary(state: State, params: Params) -> Summary:
    """The end-of-flight summary of a state (its :func:`telemetry` frame's codes and
    counters), written once for every computer that hosts the trigger."""
    return summary_of(telemetry(state, params))


def summary_of(tel: Telemetry) -> Summary:
    """The end-of-flight summary of a telemetry frame (any core's)."""
    return Summary(deploy_reason=tel.deploy_reason, final_mode=tel.mode, faults=tel.faults,
                   invalid_samples=tel.invalid_samples, saturated_samples=tel.saturated_samples,
                   spikes_rejected=tel.spikes_rejected, frames_rejected=tel.frames_rejected)


def event_ids(mask: int) -> list[EventId]:
    """The event ids set in a mask, in id order."""
    return [e for e in EventId if mask & (1 << int(e))]


def format_event(event: EventId, frame: Telemetry) -> str:
    """An event's message with a telemetry frame's fields."""
    return EVENTS[event].message.format(**frame._asdict())


def fault_names(mask: int) -> list[str]:
    """The latched fault flags set in a mask."""
    return [f.name for f in Fault if mask & (1 << int(f))]

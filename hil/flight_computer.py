"""The flight computer: :func:`flightsw.step` behind MAVLink (the core, without I/O).

:class:`FlightComputer` turns received messages into ``flightsw`` calls and
returns the messages to send; the process loop in :mod:`hil.fc_process` owns
the links and the log, and replay (:mod:`hil.replay`) drives a fresh core from
a log. Two clocks:

* **lockstep** (software-in-the-loop): the only clock is ``HIL_SENSOR.time_usec``
  (any uint64); tick = round(time_usec * rate / 1e6). The step runs when every
  channel ``0 .. n_channels-1`` of one tick has arrived (stamps within the same
  period are one sample); a repeated frame of the last stepped tick gets the same
  reply again (the simulator re-sends on a timeout). After the first step, a frame
  stamped more than ``max_advance_s`` ahead of the last stepped sample is refused
  (counted, one CLOCK_JUMP event until the next good step): a glitched or forged
  stamp must not fast-forward the trigger's timers (an arm timeout would deploy
  before entry).
* **real time** (hardware-in-the-loop): the core steps at the ticks of the
  flight computer's own monotonic clock (:meth:`FlightComputer.clock_step`),
  with the newest frame of each channel received since the previous step; a
  channel with none is an invalid sample, so the trigger's backup timers keep
  counting ticks of the flight computer's clock when the sensor goes silent.
  A skipped tick is a cycle slip; a frame superseded before it was used is late.

PARAM_SET must carry the parameter's own MAV_PARAM_TYPE (REAL32 for a float,
INT32 for an integer or a choice, C-cast): a value of another type is refused
with PARAM_ERROR (``MAV_PARAM_ERROR_TYPE_MISMATCH``), never reinterpreted. The
sample rate (``FSW_RATE_HZ``) is the clock every stamp and timer is read in, so
it cannot change once the sensor stream has begun (PARAM_ERROR
``MAV_PARAM_ERROR_PERMISSION_DENIED``): a new rate would round every later stamp
to a tick the trigger has already passed.

Ground commands (COMMAND_LONG) are checked on arrival and applied before the
next step, with that step's tick, and acknowledged then: the same place
``sim.closedloop.flight.fly`` applies a scripted command.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

from flightsw.parameters import (
    PARAMETERS,
    PARAMETERS_BY_ID,
    Parameter,
    ParameterError,
    build_params,
    seconds_to_ticks,
    set_parameter,
)
from flightsw.trigger import (
    EVENTS,
    Command,
    CommandId,
    CommandResult,
    Inputs,
    Mode,
    Readout,
    Severity,
    Summary,
    Telemetry,
    event_ids,
    format_event,
)
from hil.mavlink import (
    FC_COMPONENT_ID,
    FC_SYSTEM_ID,
    MAV,
    UPDATED_XACC,
    UPDATED_XACC_SATURATED,
)
from sim.ccore import CORES, core_named
from sim.closedloop.eventlog import EVENT_COLUMNS, write_event_row

#: Where an outgoing message goes: the simulator (sensor) link, the ground link,
#: or back on the link its request came from.
TO_SIM = "sim"
TO_GCS = "gcs"
TO_SOURCE = "source"

SEVERITY = {Severity.INFO: MAV.MAV_SEVERITY_INFO, Severity.WARNING: MAV.MAV_SEVERITY_WARNING,
            Severity.FAULT: MAV.MAV_SEVERITY_CRITICAL}
#: flight-computer events (not flightsw's): name -> (MAV severity, message format)
FC_EVENTS = {
    "SENSOR_WATCHDOG": (MAV.MAV_SEVERITY_CRITICAL,
                        "sensor watchdog: no valid sample for {seconds:.2f} s at tick {tick}; "
                        "backup timers run on the flight computer clock"),
    "SENSOR_RESUMED": (MAV.MAV_SEVERITY_INFO, "sensor samples resumed at tick {tick}"),
    "CYCLE_SLIP": (MAV.MAV_SEVERITY_WARNING, "cycle slip: {ticks} tick(s) skipped before tick "
                   "{tick}"),
    "LATE_FRAME": (MAV.MAV_SEVERITY_WARNING, "late sensor frame on channel {channel} at tick "
                   "{tick} (superseded before use)"),
    "CLOCK_JUMP": (MAV.MAV_SEVERITY_CRITICAL, "sensor frame {ticks} ticks ahead of tick {tick} "
                   "refused (at most {limit} per frame): the clock does not jump"),
    "LOG_WRITE_FAILED": (MAV.MAV_SEVERITY_WARNING, "telemetry log write failed at tick {tick} "
                         "({error}): {lost} record(s) lost so far; flying on"),
}
#: time_boot_ms (NAMED_VALUE_FLOAT) is the sensor clock's milliseconds modulo 2^32: a
#: uint32 that wraps, as MAVLink's boot time does after 49.7 days.
TIME_BOOT_MS_MODULUS = 2**32
#: Below this many microseconds a float holds a stamp exactly (2^53).
_EXACT_FLOAT_US = 2**53
#: NAMED_VALUE_FLOAT names (at most 10 characters) and their telemetry fields.
NAMED_VALUES = (("FILT_DECEL", "filtered_mps2"), ("PEAK", "peak_mps2"), ("RATIO", "ratio"),
                ("THRESHOLD", "threshold_mps2"), ("MODE", "mode"), ("VOTES", "vote_count"),
                ("FALLS", "fall_count"), ("ONSETS", "onset_count"))
STATUSTEXT_LEN = 50
#: The per-tick readout the flight computer keeps with ``record_readout``: the tick and
#: :class:`flightsw.trigger.Readout`'s fields (the history's column names).
READOUT_FIELDS = ("tick", *Readout._fields)
#: HIL_ACTUATOR_CONTROLS.controls: channel 0 is the deploy output.
_CONTROLS_SAFE = (0.0,) * 16
_CONTROLS_DEPLOY = (1.0,) + (0.0,) * 15
#: MAV_PARAM_ERROR values of PARAM_ERROR.error (MAVLink common.xml; TYPE_MISMATCH is newer
#: than pymavlink 2.4.50's dialect, so it is spelled here with its value).
PARAM_ERROR_PERMISSION_DENIED = MAV.MAV_PARAM_ERROR_PERMISSION_DENIED
PARAM_ERROR_TYPE_MISMATCH = 7
#: Parameters that set the clock itself: fixed once the sensor stream has begun.
CLOCK_PARAMETERS = frozenset({"sample_rate_hz"})
#: Lockstep: the most one sensor frame may advance the flight computer's clock, s.
DEFAULT_MAX_ADVANCE_S = 1.0
#: Its allowed range, s, open below (a bound under one tick allows one tick), an hour above.
MAX_ADVANCE_RANGE_S = (0.0, 3600.0)


def single_precision_value(x: float) -> float:
    """The shortest decimal that rounds to the same IEEE single as ``x``.

    A parameter set from the ground arrives as a REAL32; 0.12 arrives as
    0.1199999973. The parameter takes the decimal the operator meant.
    """
    if not math.isfinite(x):
        return x
    target = struct.pack("<f", x)
    for digits in range(1, 10):
        y = float(f"{x:.{digits}g}")
        if struct.pack("<f", y) == target:
            return y
    return float(struct.unpack("<f", target)[0])


def param_type(p: Parameter) -> int:
    """The MAV_PARAM_TYPE of a table row (ints and choices travel as C-cast INT32)."""
    return MAV.MAV_PARAM_TYPE_REAL32 if p.kind == "float" else MAV.MAV_PARAM_TYPE_INT32


def wire_value(p: Parameter, value: object) -> float:
    """A parameter value as PARAM_VALUE.param_value (a choice is its index)."""
    if p.kind == "choice":
        return float(p.choices.index(str(value)))
    return float(value)  # type: ignore[arg-type]


@dataclass
class Counters:
    """What the flight computer saw (all counts)."""

    frames: int = 0
    steps: int = 0
    duplicate_frames: int = 0
    stale_frames: int = 0
    unused_channel_frames: int = 0
    late_frames: int = 0
    cycle_slips: int = 0
    slipped_ticks: int = 0
    watchdog_trips: int = 0
    commands_accepted: int = 0
    commands_denied: int = 0
    commands_not_for_us: int = 0
    params_set: int = 0
    params_refused: int = 0
    clock_jumps_refused: int = 0
    log_write_failures: int = 0

    def as_dict(self) -> dict[str, int]:
        """JSON-ready."""
        return dict(self.__dict__)


@dataclass
class FlightComputer:
    """``flightsw`` behind MAVLink messages (no I/O, no clock of its own).

    Parameters
    ----------
    values : dict
        Flight-software parameter values by name (validated here).
    lockstep : bool
        Lockstep clock (SIL) or the flight computer's own clock (HIL).
    system_id, component_id : int
        This flight computer's MAVLink identity.
    watchdog_s : float
        Real time: raise SENSOR_WATCHDOG after this long without a valid sample.
    max_advance_s : float
        Lockstep: the most one sensor frame may advance the clock, s; a frame
        stamped further ahead is refused (CLOCK_JUMP). The simulator advances one
        tick a frame (two across a dropped frame), so the default, 1 s, is 100
        ticks at 100 Hz.
    """

    values: dict[str, Any] = field(default_factory=dict)
    lockstep: bool = True
    system_id: int = FC_SYSTEM_ID
    component_id: int = FC_COMPONENT_ID
    watchdog_s: float = 0.2
    max_advance_s: float = DEFAULT_MAX_ADVANCE_S
    #: keep the trigger's readout of every stepped tick (``readout`` in the report):
    #: what SIL's ``--history`` and ``--plot`` show of the flight software's side
    record_readout: bool = False
    #: the trigger's code: ``"python"`` (flightsw.trigger) or ``"c"`` (flightsw/c,
    #: :mod:`sim.ccore`); the same outputs bit for bit (tests/differential)
    core: str = "python"

    def __post_init__(self) -> None:
        if self.core not in CORES:
            raise ParameterError([f"core = {self.core!r} is not one of {sorted(CORES)}"])
        lo, hi = MAX_ADVANCE_RANGE_S
        if not (math.isfinite(self.max_advance_s) and lo < self.max_advance_s <= hi):
            raise ParameterError([f"max_advance_s = {self.max_advance_s!r} s is out of range; "
                                  f"allowed ({lo:g}, {hi:g}] s"])
        self.params = build_params(self.values)  # ParameterError names every problem
        self.values = dict(self.values)
        self.trigger = core_named(self.core)
        self.state = self.trigger.initial_state(self.params)
        self.counters = Counters()
        self.event_log: list[list[float]] = []
        self.fc_events: list[dict[str, Any]] = []
        self.readout: dict[str, list[float]] = {k: [] for k in READOUT_FIELDS}
        self.deploy_peak_mps2: float | None = None
        self.deploy_tick: int | None = None
        #: the sensor tick of the newest sample the deploy was decided on: the deploy
        #: tick itself in lockstep; in real time its frame's own stamp, which differs
        #: from the flight computer's tick by the phase of the two clocks (None: decided
        #: on a tick without a frame, a timer's)
        self.deploy_sample_tick: int | None = None
        #: lockstep: frames waiting for the rest of their tick's channels, by tick, with
        #: the newest stamp among them
        self._pending: dict[int, tuple[dict[int, tuple[float, bool, bool]], int]] = {}
        self._last_time_usec = -1
        self._first_time_usec = -1
        self._jump_reported = False
        self._last_reply: Any = None
        self._latest: dict[int, tuple[int, float, bool, bool]] = {}
        self._last_seen_sensor: dict[int, int] = {}
        self._last_clock_tick = -1
        self._last_valid_tick = -1
        self._watchdog_tripped = False
        self._tel_slot = -1
        self._hb_slot = -1
        self._text_id = 0
        #: commands waiting for the next step: (message, flightsw command, the link to answer)
        self._queued: list[tuple[Any, int, str]] = []
        self._acks: dict[tuple[int, int, float], list[tuple[str, Any]]] = {}

    # --------------------------------------------------------------- inputs
    @property
    def clock_time_usec(self) -> int:
        """The time of the last stepped sample, us (-1 before the first)."""
        return self._last_time_usec

    @property
    def rate_hz(self) -> float:
        """The sample rate, Hz."""
        return self.params.sample_rate_hz

    @property
    def first_time_usec(self) -> int:
        """The time of the first stepped sample, us (-1 before it)."""
        return self._first_time_usec

    def tick_of(self, time_usec: int) -> int:
        """The sample tick of a sensor time, us (any uint64).

        In floats below 2^53 us (where a float holds the stamp exactly), exactly in
        rationals above, where the float product would round to several ticks.
        """
        if time_usec < _EXACT_FLOAT_US:
            return round(time_usec * self.rate_hz / 1e6)
        return round(Fraction(time_usec) * Fraction(self.rate_hz) / 1_000_000)

    def time_usec_of(self, tick: int) -> int:
        """The time of a tick, us."""
        return round(tick * 1e6 / self.rate_hz)

    def handle(self, msg: Any, source: str = TO_SOURCE) -> list[tuple[str, Any]]:
        """The messages to send in answer to one received message.

        ``source`` is where answers to it go (:data:`TO_SIM` or :data:`TO_GCS`, the link
        it came in on): a command's acknowledgement, sent at the step that applies it,
        goes back to the link the command came from, not the one whose frame triggered
        the step.
        """
        kind = msg.get_type()
        if kind == "HIL_SENSOR":
            return self._on_sensor(msg)
        if kind == "COMMAND_LONG":
            return self._on_command(msg, source)
        if kind == "PARAM_REQUEST_LIST":
            if self._for_us(msg, allow_broadcast_component=True):
                return [(source, self._param_value(i)) for i in range(len(PARAMETERS))]
            return []
        if kind == "PARAM_REQUEST_READ":
            return self._on_param_read(msg, source)
        if kind == "PARAM_SET":
            return self._on_param_set(msg, source)
        return []  # HEARTBEAT and the like: nothing to answer

    def _for_us(self, msg: Any, allow_broadcast_component: bool = False) -> bool:
        comp_ok = msg.target_component == self.component_id or (
            allow_broadcast_component and msg.target_component == 0)
        return msg.target_system == self.system_id and comp_ok

    def _on_sensor(self, msg: Any) -> list[tuple[str, Any]]:
        c = self.counters
        c.frames += 1
        channel = int(msg.id)
        if channel >= self.params.n_channels:
            c.unused_channel_frames += 1
            return []
        sample = (float(msg.xacc), bool(msg.fields_updated & UPDATED_XACC),
                  bool(msg.fields_updated & UPDATED_XACC_SATURATED))
        t_us = int(msg.time_usec)
        if not self.lockstep:
            tick = self.tick_of(t_us)
            last = self._last_seen_sensor.get(channel, -1)
            if t_us <= last:
                c.stale_frames += 1
                return []
            self._last_seen_sensor[channel] = t_us
            if channel in self._latest:
                c.late_frames += 1
                out = self._fc_event("LATE_FRAME", self.state.tick + 1, channel=channel)
                self._latest[channel] = (tick, *sample)
                return out
            self._latest[channel] = (tick, *sample)
            return []
        # frames are assembled by the tick their stamp rounds to, not by the exact
        # microsecond: channels stamped a few us apart within one period are one sample
        tick = self.tick_of(t_us)
        if self._last_time_usec >= 0 and tick == self.state.tick:
            c.duplicate_frames += 1  # a re-send of the tick just stepped: the same reply
            return [(TO_SIM, self._last_reply)] if self._last_reply is not None else []
        if tick <= self.state.tick:
            c.stale_frames += 1
            return []
        if self._last_time_usec >= 0 and tick - self.state.tick > self._max_advance_ticks:
            c.clock_jumps_refused += 1
            if self._jump_reported:
                return []
            self._jump_reported = True
            return self._fc_event("CLOCK_JUMP", int(self.state.tick),
                                  ticks=tick - int(self.state.tick),
                                  limit=self._max_advance_ticks)
        frames, latest_us = self._pending.get(tick, ({}, t_us))
        frames[channel] = sample
        latest_us = max(latest_us, t_us)
        if len(frames) < self.params.n_channels:
            self._pending[tick] = (frames, latest_us)
            return []
        self._pending.pop(tick, None)
        for old in [k for k in self._pending if k < tick]:
            del self._pending[old]
        self._jump_reported = False
        # the reply echoes the newest stamp of the set (the simulator's own, when it
        # stamps every channel alike)
        return self._step(tick, latest_us, frames, tick)

    def clock_step(self, tick: int) -> list[tuple[str, Any]]:
        """Real time: step at the flight computer's tick with the frames received since the last.

        A tick more than one after the last is a cycle slip (counted, one event); so is a
        first step after tick 0 (the clock ran before the loop first stepped), so every
        tick of the clock is either stepped or counted as slipped.
        """
        out: list[tuple[str, Any]] = []
        c = self.counters
        if tick <= self._last_clock_tick:
            return out
        if tick > self._last_clock_tick + 1:
            skipped = tick - self._last_clock_tick - 1
            c.cycle_slips += 1
            c.slipped_ticks += skipped
            out += self._fc_event("CYCLE_SLIP", tick, ticks=skipped)
        self._last_clock_tick = tick
        frames = {ch: (x, ok, sat) for ch, (_t, x, ok, sat) in self._latest.items()}
        newest = max((t for t, *_ in self._latest.values()), default=None)
        self._latest.clear()
        out += self._step(tick, self.time_usec_of(tick), frames, newest)
        return out

    # ----------------------------------------------------------------- step
    def _step(self, tick: int, time_usec: int, frames: dict[int, tuple[float, bool, bool]],
              sample_tick: int | None = None) -> list[tuple[str, Any]]:
        x = [0.0, 0.0, 0.0]
        ok = [False, False, False]
        sat = [False, False, False]
        for ch, (xc, okc, satc) in frames.items():
            x[ch] = xc
            ok[ch] = okc
            sat[ch] = satc
        p = self.params
        out: list[tuple[str, Any]] = self._apply_commands(tick) if self._queued else []
        self.state, result = self.trigger.step(self.state, Inputs(tick, (x[0], x[1], x[2]),
                                                     (ok[0], ok[1], ok[2]),
                                                     (sat[0], sat[1], sat[2])), p)
        self.counters.steps += 1
        self._last_time_usec = time_usec
        if self._first_time_usec < 0:
            self._first_time_usec = time_usec
        deploy = self.state.mode == Mode.DEPLOY_COMMANDED
        rate = p.sample_rate_hz
        slot = math.floor(tick * 10 / rate)
        # the telemetry frame is built only on the ticks that send it (10 Hz, events,
        # the deploy): most ticks need none
        tel = (self.trigger.telemetry(self.state, p) if result.events or slot != self._tel_slot or (
            deploy and self.deploy_tick is None) or self.record_readout else None)
        if self.record_readout:
            self.readout["tick"].append(float(tick))
            for k, v in self.trigger.readout(self.state, p)._asdict().items():
                self.readout[k].append(float(v))
        if deploy and self.deploy_tick is None:
            self.deploy_tick = int(self.state.deploy_tick)
            self.deploy_sample_tick = sample_tick
            self.deploy_peak_mps2 = float(tel.peak_mps2)  # type: ignore[union-attr]
        flags = MAV.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP if self.lockstep else 0
        reply = MAV.MAVLink_hil_actuator_controls_message(
            time_usec, _CONTROLS_DEPLOY if deploy else _CONTROLS_SAFE, self._base_mode(), flags)
        self._last_reply = reply
        out.append((TO_SIM, reply))
        if result.events:
            out += self._events(tick, result.events, tel)  # type: ignore[arg-type]
        out += self._watchdog(tick, any(ok))
        if slot != self._tel_slot:
            self._tel_slot = slot
            ms = self.time_boot_ms(tick)
            out += [(TO_GCS, MAV.MAVLink_named_value_float_message(
                ms, name.encode(), float(getattr(tel, f)))) for name, f in NAMED_VALUES]
        hb = math.floor(tick / rate)
        if hb != self._hb_slot:
            self._hb_slot = hb
            out.append((TO_GCS, self.heartbeat()))
        return out

    def time_boot_ms(self, tick: int) -> int:
        """NAMED_VALUE_FLOAT's time_boot_ms of a tick: the sensor clock's milliseconds,
        round(tick * 1000 / rate), modulo 2^32 (:data:`TIME_BOOT_MS_MODULUS`)."""
        if tick < _EXACT_FLOAT_US // 1000:
            ms = round(tick * 1000 / self.rate_hz)
        else:
            ms = round(Fraction(tick * 1000) / Fraction(self.rate_hz))
        return ms % TIME_BOOT_MS_MODULUS

    @property
    def _max_advance_ticks(self) -> int:
        return seconds_to_ticks(self.max_advance_s, self.rate_hz, round_up=False, minimum=1)

    def _watchdog(self, tick: int, any_valid: bool) -> list[tuple[str, Any]]:
        if any_valid:
            self._last_valid_tick = tick
            if self._watchdog_tripped:
                self._watchdog_tripped = False
                return self._fc_event("SENSOR_RESUMED", tick)
            return []
        if self.lockstep or self._watchdog_tripped:
            return []
        since = tick - self._last_valid_tick if self._last_valid_tick >= 0 else tick + 1
        if since >= seconds_to_ticks(self.watchdog_s, self.rate_hz, round_up=True, minimum=1):
            self._watchdog_tripped = True
            self.counters.watchdog_trips += 1
            return self._fc_event("SENSOR_WATCHDOG", tick, seconds=since / self.rate_hz)
        return []

    def _events(self, tick: int, mask: int, tel: Telemetry) -> list[tuple[str, Any]]:
        row: list[Any] = [0.0] * len(EVENT_COLUMNS)
        write_event_row(row, tick, mask, tel)  # the closed loop's own row layout
        self.event_log.append([float(x) for x in row])
        out: list[tuple[str, Any]] = []
        frame = tel._replace(tick=tick)  # the event's own tick, as in sim.closedloop.loop's log
        for e in event_ids(mask):
            out += self._statustext(SEVERITY[EVENTS[e].severity], format_event(e, frame))
        return out

    def _fc_event(self, name: str, tick: int, **fields: Any) -> list[tuple[str, Any]]:
        severity, fmt = FC_EVENTS[name]
        text = fmt.format(tick=tick, **fields)
        self.fc_events.append({"tick": tick, "name": name, "message": text, **fields})
        return self._statustext(severity, text)

    def _statustext(self, severity: int, text: str) -> list[tuple[str, Any]]:
        data = text.encode("ascii", "replace")
        if len(data) <= STATUSTEXT_LEN:
            return [(TO_GCS, MAV.MAVLink_statustext_message(severity, data, 0, 0))]
        # MAVLink 2 chunking: one id, chunk_seq 0.., a short (or empty) chunk ends it
        self._text_id = self._text_id % 65535 + 1
        chunks = [data[i:i + STATUSTEXT_LEN] for i in range(0, len(data), STATUSTEXT_LEN)]
        if len(chunks[-1]) == STATUSTEXT_LEN:
            chunks.append(b"")
        return [(TO_GCS, MAV.MAVLink_statustext_message(severity, ch, self._text_id, i))
                for i, ch in enumerate(chunks)]

    # -------------------------------------------------------------- ground
    def _base_mode(self) -> int:
        mode = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV.MAV_MODE_FLAG_HIL_ENABLED
        if self.state.mode != Mode.SAFE:
            mode |= MAV.MAV_MODE_FLAG_SAFETY_ARMED
        return mode

    def heartbeat(self) -> Any:
        """HEARTBEAT: custom_mode is the trigger mode, base_mode carries the armed flag."""
        st = self.state
        if st.faults:
            status = MAV.MAV_STATE_CRITICAL
        elif st.mode == Mode.SAFE:
            status = MAV.MAV_STATE_STANDBY
        else:
            status = MAV.MAV_STATE_ACTIVE
        return MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_PARACHUTE, MAV.MAV_AUTOPILOT_INVALID,
                                             self._base_mode(), int(st.mode), status, 3)

    def _on_command(self, msg: Any, source: str) -> list[tuple[str, Any]]:
        """Check a COMMAND_LONG; a valid arm or parachute command waits for the next step.

        A retransmission (confirmation > 0) of a command already answered gets
        the same ACK again and is not applied twice.
        """
        c = self.counters
        if msg.target_system not in (self.system_id, 0):
            c.commands_not_for_us += 1
            return []
        cmd = msg.command
        key = (msg.get_srcSystem(), cmd, float(msg.param1))
        if msg.confirmation > 0:
            if key in self._acks:
                return list(self._acks[key])
            if any(k == key for k in ((m.get_srcSystem(), m.command, float(m.param1))
                                      for m, _, _ in self._queued)):
                return []  # still waiting for its step
        self._acks.pop(key, None)
        fsw_cmd: int | None = None
        if cmd == MAV.MAV_CMD_COMPONENT_ARM_DISARM:
            fsw_cmd = {1.0: CommandId.ARM, 0.0: CommandId.DISARM}.get(float(msg.param1))
        elif cmd == MAV.MAV_CMD_DO_PARACHUTE:
            fsw_cmd = {float(MAV.PARACHUTE_DISABLE): CommandId.INHIBIT,
                       float(MAV.PARACHUTE_ENABLE): CommandId.RELEASE_INHIBIT,
                       float(MAV.PARACHUTE_RELEASE): CommandId.FORCE_DEPLOY}.get(
                           float(msg.param1))
        else:
            return self._ack(msg, MAV.MAV_RESULT_UNSUPPORTED, source)
        if not self._for_us(msg):
            # a broadcast (or another component's) arm or release is never obeyed
            return self._ack(msg, MAV.MAV_RESULT_DENIED, source) + self._statustext(
                MAV.MAV_SEVERITY_WARNING,
                f"command {cmd} denied: not addressed to {self.system_id}/{self.component_id}")
        if fsw_cmd is None:
            return self._ack(msg, MAV.MAV_RESULT_DENIED, source)
        self._queued.append((msg, fsw_cmd, source))
        return []

    def _ack(self, msg: Any, result: int, dest: str) -> list[tuple[str, Any]]:
        c = self.counters
        if result == MAV.MAV_RESULT_ACCEPTED:
            c.commands_accepted += 1
        else:
            c.commands_denied += 1
        out = [(dest, MAV.MAVLink_command_ack_message(
            msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))]
        self._acks[(msg.get_srcSystem(), msg.command, float(msg.param1))] = out
        return out

    def _apply_commands(self, tick: int) -> list[tuple[str, Any]]:
        """The queued commands, applied before the step of ``tick`` (as the closed loop does)."""
        out: list[tuple[str, Any]] = []
        queued, self._queued = self._queued, []
        for msg, fsw_cmd, source in queued:
            self.state, resp = self.trigger.handle_command(self.state, Command(tick, fsw_cmd),
                                                           self.params)
            if resp.accepted:
                result = MAV.MAV_RESULT_ACCEPTED
            elif resp.result == CommandResult.REJECTED_MODE:
                result = MAV.MAV_RESULT_TEMPORARILY_REJECTED
            else:
                result = MAV.MAV_RESULT_DENIED
            out += self._ack(msg, result, source)
            if resp.events:
                out += self._events(tick, resp.events,
                                    self.trigger.telemetry(self.state, self.params))
        return out

    def _param_value(self, index: int) -> Any:
        p = PARAMETERS[index]
        value = self.values.get(p.name, p.default)
        return MAV.MAVLink_param_value_message(p.param_id.encode(), wire_value(p, value),
                                               param_type(p), len(PARAMETERS), index)

    def _on_param_read(self, msg: Any, source: str) -> list[tuple[str, Any]]:
        if not self._for_us(msg, allow_broadcast_component=True):
            return []
        if msg.param_index >= 0:
            if msg.param_index >= len(PARAMETERS):
                return self._statustext(MAV.MAV_SEVERITY_WARNING,
                                        f"no parameter with index {msg.param_index}")
            return [(source, self._param_value(msg.param_index))]
        pid = _text(msg.param_id)
        p = PARAMETERS_BY_ID.get(pid)
        if p is None:
            return self._statustext(MAV.MAV_SEVERITY_WARNING, f"no parameter {pid}")
        return [(source, self._param_value(PARAMETERS.index(p)))]

    def _on_param_set(self, msg: Any, source: str) -> list[tuple[str, Any]]:
        if not self._for_us(msg, allow_broadcast_component=True):
            return []
        pid = _text(msg.param_id)
        p = PARAMETERS_BY_ID.get(pid)
        if p is None:
            self.counters.params_refused += 1
            return self._statustext(MAV.MAV_SEVERITY_WARNING, f"PARAM_SET: no parameter {pid}")
        kind = int(msg.param_type)
        if kind != param_type(p):
            return self._param_refused(msg, p, PARAM_ERROR_TYPE_MISMATCH,
                                       f"sent as {_param_type_name(kind)}, the parameter is "
                                       f"{_param_type_name(param_type(p))}; refused, not "
                                       "reinterpreted", source)
        if p.name in CLOCK_PARAMETERS and (self.counters.frames or self.counters.steps):
            return self._param_refused(msg, p, PARAM_ERROR_PERMISSION_DENIED,
                                       "the sensor clock's rate cannot change once the "
                                       "sensor stream has begun (restart the flight "
                                       "computer with the new rate)", source)
        raw = float(msg.param_value)
        value: object
        if p.kind == "choice":
            i = int(raw) if raw.is_integer() else -1
            value = p.choices[i] if 0 <= i < len(p.choices) else raw
        elif p.kind == "int":
            value = int(raw) if raw.is_integer() else raw
        else:
            value = single_precision_value(raw)
        try:
            new = set_parameter(self.values, p.name, value, self.state.mode != Mode.SAFE)
        except ParameterError as exc:
            self.counters.params_refused += 1
            out = self._statustext(MAV.MAV_SEVERITY_WARNING, f"PARAM_SET {pid}: {exc}")
            return [(source, self._param_value(PARAMETERS.index(p))), *out]
        self.values = new
        self.params = build_params(new)
        self.counters.params_set += 1
        return [(source, self._param_value(PARAMETERS.index(p)))]

    def _param_refused(self, msg: Any, p: Parameter, error: int, why: str, source: str
                       ) -> list[tuple[str, Any]]:
        """A PARAM_SET refused before its value is read: PARAM_ERROR, the unchanged value
        (for a ground station that waits for PARAM_VALUE) and the reason."""
        self.counters.params_refused += 1
        index = PARAMETERS.index(p)
        return [(source, MAV.MAVLink_param_error_message(
                    msg.get_srcSystem(), msg.get_srcComponent(), p.param_id.encode(), index,
                    error)),
                (source, self._param_value(index)),
                *self._statustext(MAV.MAV_SEVERITY_WARNING, f"PARAM_SET {p.param_id}: {why}")]

    def log_failed(self, error: str, records_lost: int) -> list[tuple[str, Any]]:
        """The process could not write its telemetry log: counted, one LOG_WRITE_FAILED
        event (the caller raises it once per run of failures). The trigger flies on:
        a log is a record of the flight, never a reason to stop it."""
        self.counters.log_write_failures += 1
        return self._fc_event("LOG_WRITE_FAILED", max(int(self.state.tick), 0), error=error,
                              lost=records_lost)

    def boot_messages(self) -> list[tuple[str, Any]]:
        """What the process sends to the ground at start: a STATUSTEXT naming the clock
        and the whole parameter table (so a log carries the parameters replay needs)."""
        mode = "lockstep" if self.lockstep else "real-time"
        text = (f"chute fsw: {mode} clock, watchdog {self.watchdog_s:g} s, "
                f"max advance {self.max_advance_s:g} s, {len(PARAMETERS)} parameters")
        return [*self._statustext(MAV.MAV_SEVERITY_INFO, text),
                *((TO_GCS, self._param_value(i)) for i in range(len(PARAMETERS)))]

    # --------------------------------------------------------------- report
    def report(self) -> dict[str, Any]:
        """The flight computer's record: deploy, final state, events, counters (JSON-ready)."""
        st = self.state
        return {
            "deploy_tick": self.deploy_tick,
            "deploy_sample_tick": self.deploy_sample_tick,
            "deploy_peak_mps2": self.deploy_peak_mps2,
            # the trigger's end-of-flight summary, by the flight outcome's names
            **{k: int(v) for k, v in self.trigger.summary(st, self.params)._asdict().items()},
            "last_tick": int(st.tick),
            "core": self.core,
            "event_log": self.event_log,
            "fc_events": self.fc_events,
            "counters": self.counters.as_dict(),
            **({"readout": self.readout} if self.record_readout else {}),
        }


#: The report's summary fields :func:`named_report` names, and the keys their codes move to.
NAMED_CODES = {"deploy_reason": "deploy_reason_code", "final_mode": "final_mode_code",
               "faults": "faults_mask"}


def summary_codes(report: dict[str, Any]) -> dict[str, int]:
    """The trigger's end-of-flight summary (:class:`flightsw.trigger.Summary`'s fields) as
    integers, from a report as :meth:`FlightComputer.report` or :func:`named_report`
    gives it (the SIL merge reads ``chute fsw --json``'s named one)."""
    return {name: int(report[NAMED_CODES[name]] if NAMED_CODES.get(name) in report
                      else report[name]) for name in Summary._fields}


def named_report(report: dict[str, Any], sample_rate_hz: float) -> dict[str, Any]:
    """A flight computer's :meth:`FlightComputer.report` for a person (``chute fsw --json``):
    the deploy reason, the final mode and the latched faults by name, each code beside it
    (``deploy_reason_code``, ``final_mode_code``, ``faults_mask``), and the event log's rows
    as named events (``events``: tick, time, id, name, severity, message). The raw rows
    stay in ``event_log`` for the logs that read them."""
    import numpy as np

    from flightsw.trigger import DeployReason, fault_names
    from sim.closedloop.flight import events_from_log

    rows = report["event_log"]
    # rows of floats (FlightComputer._events writes each one so), empty or not
    log = np.array(rows).reshape(len(rows), len(EVENT_COLUMNS))
    reason, mode, mask = (int(report[k]) for k in ("deploy_reason", "final_mode", "faults"))
    return {**report,
            "deploy_reason": DeployReason(reason).name.lower(), "deploy_reason_code": reason,
            "final_mode": Mode(mode).name.lower(), "final_mode_code": mode,
            "faults": fault_names(mask), "faults_mask": mask,
            "events": events_from_log(log, len(rows), sample_rate_hz)}


def _param_type_name(kind: int) -> str:
    entry = MAV.enums["MAV_PARAM_TYPE"].get(kind)
    return entry.name.removeprefix("MAV_PARAM_TYPE_") if entry is not None else f"type {kind}"


def _text(raw: Any) -> str:
    if isinstance(raw, bytes):
        return raw.split(b"\x00", 1)[0].decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]

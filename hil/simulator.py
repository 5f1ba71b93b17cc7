"""The simulator process (``chute simulate``): plant and IMU, sensor frames out, deploy in.

The closed loop (:func:`sim.closedloop.loop.closed_loop`) with the 3-DOF plant
and, as its flight computer, :data:`REMOTE`: one on a link. Per tick k:

1. truth and the IMU sample (the skeleton's, as in ``chute run``);
2. unless the drop rule removes the frame: the scenario's ground commands due
   by k as COMMAND_LONG, then one HIL_SENSOR per channel, in one datagram on
   the sensor link (so the lockstep orders them exactly where ``fly`` applies
   them); time_usec = the sample's own time (t_k plus its jitter, from 0);
3. wait for the ACKs and the HIL_ACTUATOR_CONTROLS echoing that time; on a
   timeout everything is re-sent (counted as lost); a reply to an older time is
   a duplicate;
4. the deploy from the reply acts from tick k + 1 (the skeleton's canopy fill).

Real-time mode (HIL) paces the frames by the wall clock instead and never
waits: the deploy is the newest reply's.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flightsw.trigger import CommandId, Readout, Summary
from hil.endpoint import Endpoint
from hil.mavlink import MAV, UPDATED_XACC, UPDATED_XACC_SATURATED
from sim.closedloop.flight import prepare
from sim.closedloop.loop import (
    HISTORY_COLUMNS,
    Computer,
    ComputerSummary,
    FlightOptions,
    FlightOutcome,
    sample_offset_s,
    specialise,
)
from sim.closedloop.scenario import Scenario
from sim.closedloop.threedof import THREE_DOF, three_dof_plant
from sim.physics.dynamics import AeroConditions, TrajectoryState


class LockstepError(RuntimeError):
    """The flight computer stopped answering (after every re-send)."""


@dataclass
class SimStats:
    """What the lockstep cost and saw."""

    ticks: int = 0
    frames_sent: int = 0
    resends: int = 0
    lost_frames: int = 0
    duplicate_replies: int = 0
    commands_sent: int = 0
    commands_denied: int = 0
    dropped_by_scenario: int = 0
    wall_s: float = 0.0
    startup_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return dict(self.__dict__)


@dataclass
class SimOptions:
    """Lockstep and pacing settings."""

    fc_system_id: int = 1
    fc_component_id: int = 161
    reply_timeout_s: float = 0.05
    max_resends: int = 40
    startup_timeout_s: float = 20.0
    real_time: bool = False
    speed: float = 1.0


@dataclass
class SimResult:
    """The plant's outcome (FC-side fields as the replies showed them) and the lockstep's counts."""

    outcome: FlightOutcome
    stats: SimStats
    link: dict[str, int] = field(default_factory=dict)
    #: per-tick rows when asked for (``simulate(history=True)``)
    history: np.ndarray | None = None


_COMMANDS = {
    CommandId.ARM: (MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1.0),
    CommandId.DISARM: (MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0.0),
    CommandId.FORCE_DEPLOY: (MAV.MAV_CMD_DO_PARACHUTE, float(MAV.PARACHUTE_RELEASE)),
    CommandId.INHIBIT: (MAV.MAV_CMD_DO_PARACHUTE, float(MAV.PARACHUTE_DISABLE)),
    CommandId.RELEASE_INHIBIT: (MAV.MAV_CMD_DO_PARACHUTE, float(MAV.PARACHUTE_ENABLE)),
}


def sensor_frames(time_usec: int, accel: tuple[float, ...], valid: tuple[bool, ...],
                  saturated: tuple[bool, ...], n_channels: int) -> list[Any]:
    """One HIL_SENSOR per channel: axial specific force in xacc (m/s^2), validity and
    the sensor's saturation flag in fields_updated, the channel in id."""
    out = []
    for c in range(n_channels):
        flags = (UPDATED_XACC if valid[c] else 0) | (UPDATED_XACC_SATURATED if saturated[c]
                                                     else 0)
        out.append(MAV.MAVLink_hil_sensor_message(time_usec, accel[c], 0.0, 0.0, 0.0, 0.0, 0.0,
                                                  0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, flags, c))
    return out


def truth_messages(k: int, rate: float, velocity_mps: float, altitude_m: float,
                   decel_mps2: float) -> list[Any]:
    """The simulator's truth for a ground station: 10 Hz NAMED_VALUE_FLOAT, 1 Hz HEARTBEAT
    (on simulated time), so a ground station can overlay truth on the trigger's telemetry."""
    out: list[Any] = []
    if math.floor(k * 10 / rate) != math.floor((k - 1) * 10 / rate):
        ms = round(k * 1000 / rate)
        out += [MAV.MAVLink_named_value_float_message(ms, b"TRUE_V", velocity_mps),
                MAV.MAVLink_named_value_float_message(ms, b"TRUE_ALT", altitude_m),
                MAV.MAVLink_named_value_float_message(ms, b"TRUE_DECEL", decel_mps2)]
    if math.floor(k / rate) != math.floor((k - 1) / rate):
        out.append(MAV.MAVLink_heartbeat_message(MAV.MAV_TYPE_GENERIC, MAV.MAV_AUTOPILOT_INVALID,
                                                 MAV.MAV_MODE_FLAG_HIL_ENABLED, 0,
                                                 MAV.MAV_STATE_ACTIVE, 3))
    return out


@dataclass
class RemoteComputer:
    """A flight computer behind a link, as the closed loop sees it."""

    endpoint: Endpoint
    options: SimOptions
    stats: SimStats
    n_channels: int
    rate_hz: float
    wall0: float
    on_clock: Any = None
    ground: Endpoint | None = None
    t_us: int = 0
    deploy_seen: bool = False


def computer_tick(fc: RemoteComputer, k: int, state: TrajectoryState, aero: AeroConditions,
                  opts: FlightOptions) -> RemoteComputer:
    """The sample's own time (its jitter included; the sensor clock starts at 0) to the
    log's clock, and the truth to the ground station."""
    fc.t_us = max(0, round((k / fc.rate_hz + sample_offset_s(k, opts)) * 1e6))
    if fc.on_clock is not None:
        fc.on_clock(fc.t_us)
    if fc.ground is not None:
        fc.ground.send(truth_messages(k, fc.rate_hz, state.velocity_mps, state.altitude_m,
                                      aero.drag_per_mass_mps2))
    return fc


def computer_skip(fc: RemoteComputer, k: int) -> RemoteComputer:
    """A frame the scenario drops is not sent."""
    fc.stats.dropped_by_scenario += 1
    return fc


def computer_frame(fc: RemoteComputer, k: int, acc: tuple[float, ...], valid: tuple[bool, ...],
                   sat: tuple[bool, ...], commands: Any, ci: int, event_log: Any,
                   p: Any) -> tuple[RemoteComputer, int]:
    """The due commands and the sensor frames out; lockstep: wait for the reply."""
    due: list[int] = []
    while ci < commands.shape[0] and commands[ci, 0] <= k:
        due.append(int(commands[ci, 1]))
        ci += 1
    frames = sensor_frames(fc.t_us, acc, valid, sat, fc.n_channels)
    options, stats = fc.options, fc.stats
    if options.real_time:
        _pace(fc.wall0, k, fc.rate_hz, options.speed)
        fc.endpoint.send([*_command_messages(due, options, 0), *frames])
        stats.commands_sent += len(due)
        stats.frames_sent += len(frames)
        fc.deploy_seen = _drain(fc.endpoint, fc.deploy_seen)
    else:
        fc.deploy_seen = _exchange(fc.endpoint, due, frames, fc.t_us, options, stats)
    return fc, ci


def computer_deployed(fc: RemoteComputer) -> bool:
    """A reply has shown the deploy output."""
    return fc.deploy_seen


def computer_deploy_tick(fc: RemoteComputer, k: int) -> int:
    """The tick whose reply first showed it."""
    return k


def computer_peak(fc: RemoteComputer, p: Any) -> float:
    """Not on the sensor link (the telemetry link carries it)."""
    return math.nan


def computer_readout(fc: RemoteComputer, p: Any) -> Readout:
    """Not on the sensor link: NaN (the flight computer's per-tick readout, reported at
    the end, fills the history's trigger columns: :func:`hil.sil.merge_history`)."""
    nan = math.nan
    return Readout(reading_mps2=nan, filtered_mps2=nan, peak_mps2=nan, threshold_mps2=nan,
                   mode=0)


def computer_summary(fc: RemoteComputer, p: Any) -> ComputerSummary:
    """Not on the sensor link: a blank the flight computer's own summary replaces whole
    (:func:`hil.sil.merge`)."""
    return ComputerSummary(trigger=Summary(deploy_reason=0, final_mode=0, faults=0,
                                           invalid_samples=0, saturated_samples=0,
                                           spikes_rejected=0, frames_rejected=0),
                           events_logged=0)


#: A flight computer on a link, as the closed loop's computer.
REMOTE = Computer(tick=computer_tick, skip=computer_skip, frame=computer_frame,
                  deployed=computer_deployed, deploy_tick=computer_deploy_tick,
                  peak=computer_peak, readout=computer_readout, summary=computer_summary)
#: The closed loop with the 3-DOF plant and a flight computer on a link.
fly_remote = specialise("fly_remote", THREE_DOF, REMOTE)


def simulate(scenario: Scenario, endpoint: Endpoint, options: SimOptions,
             on_clock: Any = None, ground: Endpoint | None = None,
             history: bool = False) -> SimResult:
    """Fly the scenario's plant against a flight computer on ``endpoint``.

    Parameters
    ----------
    scenario : Scenario
        As for ``chute run``.
    endpoint : Endpoint
        The sensor link to the flight computer.
    options : SimOptions
        Lockstep or real time; timeouts.
    on_clock : callable, optional
        Called with the sample time in us before each tick's frames (log stamps).
    ground : Endpoint, optional
        Where to send the truth (:func:`truth_messages`).
    history : bool
        Keep the per-tick rows (:data:`sim.closedloop.loop.HISTORY_COLUMNS`; the
        flight-software columns are NaN: they are not on the sensor link).

    Raises
    ------
    LockstepError
        No reply after ``max_resends`` re-sends (or none at all at start-up).
    """
    setup, tables, imu_faults, commands = prepare(scenario)
    rate = setup.options.sample_rate_hz
    stats = SimStats()
    handshake(endpoint, options, rate, setup.fsw.n_channels, stats)
    fc = RemoteComputer(endpoint=endpoint, options=options, stats=stats,
                        n_channels=setup.fsw.n_channels, rate_hz=rate, wall0=time.monotonic(),
                        on_clock=on_clock, ground=ground)
    rows = setup.options.max_ticks + 1 if history else 0
    hist = np.zeros((rows, len(HISTORY_COLUMNS)))
    outcome = fly_remote(three_dof_plant(setup.plant, setup.initial), fc, setup, tables,
                         imu_faults, commands, hist, np.zeros((0, 1)))
    stats.ticks = outcome.last_tick + 1
    stats.wall_s = time.monotonic() - fc.wall0
    return SimResult(outcome, stats, endpoint.stats.as_dict(), hist if history else None)


def _command_messages(due: list[int], options: SimOptions, confirmation: int) -> list[Any]:
    out = []
    for command in due:
        mav_cmd, p1 = _COMMANDS[CommandId(command)]
        out.append(MAV.MAVLink_command_long_message(
            options.fc_system_id, options.fc_component_id, mav_cmd, confirmation, p1,
            0, 0, 0, 0, 0, 0))
    return out


def _exchange(endpoint: Endpoint, due: list[int], frames: list[Any], t_us: int,
              options: SimOptions, stats: SimStats) -> bool:
    """One lockstep tick: the due commands and the frames out, the ACKs and the reply echoing
    ``t_us`` back; returns the reply's deploy flag.

    On a timeout everything is re-sent; the commands carry confirmation 1, 2, ...
    (the MAVLink command protocol) so the flight computer answers a re-send with
    its first ACK instead of acting twice, and a repeated frame gets the cached reply.
    """
    acks_wanted = [_COMMANDS[CommandId(c)][0] for c in due]
    stats.commands_sent += len(due)
    deploy: bool | None = None
    for attempt in range(options.max_resends + 1):
        endpoint.send([*_command_messages(due, options, attempt), *frames])
        stats.frames_sent += len(frames)
        sent_at = time.monotonic()
        while True:
            left = options.reply_timeout_s - (time.monotonic() - sent_at)
            if left <= 0:
                break
            for m in endpoint.receive(left) or []:
                kind = m.get_type()
                if kind == "HIL_ACTUATOR_CONTROLS":
                    if m.time_usec == t_us:
                        deploy = m.controls[0] >= 0.5
                    else:
                        stats.duplicate_replies += 1
                elif kind == "COMMAND_ACK" and m.command in acks_wanted:
                    acks_wanted.remove(m.command)
                    if m.result != MAV.MAV_RESULT_ACCEPTED:
                        stats.commands_denied += 1
            if deploy is not None and not acks_wanted:
                return deploy
        stats.resends += 1
        stats.lost_frames += 1
    raise LockstepError(
        f"no HIL_ACTUATOR_CONTROLS for time_usec {t_us} after {options.max_resends} re-sends "
        f"of {options.reply_timeout_s:g} s")


def handshake(endpoint: Endpoint, options: SimOptions, rate_hz: float, n_channels: int,
              stats: SimStats) -> None:
    """Wait for the flight computer and check it runs the scenario's rate and channels.

    Asks for FSW_RATE_HZ and FSW_N_CHAN (PARAM_REQUEST_READ) every 0.1 s until
    the answers come, up to ``startup_timeout_s``.

    Raises
    ------
    LockstepError
        No answer in time, or a flight computer configured differently.
    """
    start = time.monotonic()
    want = {"FSW_RATE_HZ": rate_hz, "FSW_N_CHAN": float(n_channels)}
    got: dict[str, float] = {}
    while len(got) < len(want):
        if time.monotonic() - start > options.startup_timeout_s:
            raise LockstepError(f"no flight computer answered on {endpoint.link.url} within "
                                f"{options.startup_timeout_s:g} s")
        for pid in want:
            if pid not in got:
                endpoint.send([MAV.MAVLink_param_request_read_message(
                    options.fc_system_id, options.fc_component_id, pid.encode(), -1)])
        deadline = time.monotonic() + 0.1
        while time.monotonic() < deadline and len(got) < len(want):
            for m in endpoint.receive(max(0.0, deadline - time.monotonic())) or []:
                if m.get_type() == "PARAM_VALUE":
                    pid = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
                    if pid in want:
                        got[pid] = float(m.param_value)
    for pid, value in want.items():
        if got[pid] != float(value):
            raise LockstepError(f"the flight computer runs {pid} = {got[pid]:g}; the scenario "
                                f"needs {value:g}")
    stats.startup_s = time.monotonic() - start


def _pace(wall0: float, k: int, rate: float, speed: float) -> None:
    deadline = wall0 + k / (rate * speed)
    while True:
        delay = deadline - time.monotonic()
        if delay <= 0:
            return
        time.sleep(min(delay, 0.01))


def _drain(endpoint: Endpoint, deploy_seen: bool) -> bool:
    while True:
        msgs = endpoint.receive(0.0)
        if msgs is None:
            return deploy_seen
        for m in msgs:
            if m.get_type() == "HIL_ACTUATOR_CONTROLS" and m.controls[0] >= 0.5:
                deploy_seen = True



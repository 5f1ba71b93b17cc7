"""The on-board flight computer of the closed loop: :mod:`flightsw` called in process.

Its hooks (:data:`ONBOARD`) are what :func:`sim.closedloop.loop.closed_loop`
calls; its state is an :class:`OnboardComputer` (the trigger's State and the
count of logged events).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from flightsw.parameters import Params
from flightsw.trigger import (
    Command,
    Inputs,
    Mode,
    Readout,
    State,
    handle_command,
    initial_state,
    readout,
    step,
    summary,
    telemetry,
)
from sim.closedloop.loop import (
    Computer,
    ComputerSummary,
    FlightOptions,
    log_event,
)
from sim.physics.dynamics import AeroConditions, TrajectoryState


class OnboardComputer(NamedTuple):
    """The trigger's state and how many events it has logged."""

    fsw: State
    events: int


def onboard_computer(params: Params) -> OnboardComputer:
    """A trigger at power-on (:func:`flightsw.initial_state`)."""
    return OnboardComputer(fsw=initial_state(params), events=0)


def computer_tick(fc: OnboardComputer, k: int, state: TrajectoryState, aero: AeroConditions,
                  opts: FlightOptions) -> OnboardComputer:
    """Nothing happens on board between frames."""
    return fc


def computer_skip(fc: OnboardComputer, k: int) -> OnboardComputer:
    """A dropped frame: the trigger does not run this tick."""
    return fc


def computer_frame(fc: OnboardComputer, k: int, acc: tuple[float, float, float],
                   valid: tuple[bool, bool, bool], sat: tuple[bool, bool, bool],
                   commands: np.ndarray, ci: int, event_log: np.ndarray,
                   p: Params) -> tuple[OnboardComputer, int]:
    """The commands due by ``k``, then one :func:`flightsw.step` on the sample.

    A command takes effect before the next step the flight software runs (a
    flight computer behind a link applies it with the next frame it receives).
    """
    fsw = fc.fsw
    n_events = fc.events
    while ci < commands.shape[0] and commands[ci, 0] <= k:
        fsw, resp = handle_command(fsw, Command(k, commands[ci, 1]), p)
        if resp.events != 0:
            n_events = log_event(event_log, n_events, k, resp.events, telemetry(fsw, p))
        ci += 1
    fsw, out = step(fsw, Inputs(k, acc, valid, sat), p)
    if out.events != 0:
        n_events = log_event(event_log, n_events, k, out.events, telemetry(fsw, p))
    return OnboardComputer(fsw=fsw, events=n_events), ci


def computer_deployed(fc: OnboardComputer) -> bool:
    """The trigger is in DEPLOY_COMMANDED."""
    return fc.fsw.mode == Mode.DEPLOY_COMMANDED


def computer_deploy_tick(fc: OnboardComputer, k: int) -> int:
    """The trigger's own deploy tick."""
    return fc.fsw.deploy_tick


def computer_peak(fc: OnboardComputer, p: Params) -> float:
    """The peak the trigger holds, m/s^2."""
    return telemetry(fc.fsw, p).peak_mps2


def computer_readout(fc: OnboardComputer, p: Params) -> Readout:
    """Reading, filtered value, peak, threshold and mode for the history."""
    return readout(fc.fsw, p)


def computer_summary(fc: OnboardComputer, p: Params) -> ComputerSummary:
    """The trigger's reason, mode, faults and counters at the end, and the events logged."""
    return ComputerSummary(trigger=summary(fc.fsw, p), events_logged=fc.events)


#: The on-board computer's hooks.
ONBOARD = Computer(tick=computer_tick, skip=computer_skip, frame=computer_frame,
                   deployed=computer_deployed, deploy_tick=computer_deploy_tick,
                   peak=computer_peak, readout=computer_readout, summary=computer_summary)

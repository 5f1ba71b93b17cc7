"""The on-board flight computer flying the trigger in C (``flightsw/c``), compiled only.

:data:`C_ONBOARD` is :data:`sim.closedloop.onboard.ONBOARD` with the trigger's six
stages run by the C unit: each hook calls ``trigger_step_values``,
``trigger_command_values`` and ``trigger_telemetry_values`` as numba external
functions (bound by symbol name, so the compiled kernel is cached like the others).
The state lives in the C unit's own layout, in a float64 array (8-byte aligned, as
``trigger_state_t`` needs). Before anything using these hooks is compiled or loaded,
:func:`load_c_library` makes the symbols known to numba's linker; a Python caller of
the hooks without compiling them gets numba's "not callable" error, which is why
:func:`sim.closedloop.flight.run` flies the C core compiled only.
"""

from __future__ import annotations

import ctypes
from functools import cache
from typing import NamedTuple

import numpy as np
from numba import types as nt

from flightsw.parameters import Params
from flightsw.trigger import Readout, Telemetry, readout_of, summary_of
from sim.ccore import TELEMETRY_VALUES, CParams, CState, library, telemetry_from_values
from sim.closedloop.loop import Computer, ComputerSummary, FlightOptions, log_event
from sim.physics.dynamics import AeroConditions, TrajectoryState

#: Words (float64) of the state and parameter buffers (the C structures' sizes, rounded up).
STATE_WORDS = -(-ctypes.sizeof(CState) // 8)
PARAMS_WORDS = -(-ctypes.sizeof(CParams) // 8)
#: ``TRIGGER_N_PARAMS_VALUES``.
PARAMS_VALUES = len(Params._fields)

_VP = nt.voidptr
PARAMS_FROM_VALUES = nt.ExternalFunction("trigger_params_from_values", nt.void(_VP, _VP))
INIT = nt.ExternalFunction("trigger_init", nt.void(_VP, _VP))
STEP_VALUES = nt.ExternalFunction("trigger_step_values", nt.int32(
    _VP, _VP, nt.int64, nt.float64, nt.float64, nt.float64, nt.uint32, _VP))
COMMAND_VALUES = nt.ExternalFunction("trigger_command_values", nt.int32(
    _VP, _VP, nt.int64, nt.int32, _VP))
TELEMETRY_VALUES_OF = nt.ExternalFunction("trigger_telemetry_values", nt.void(_VP, _VP, _VP))
MODE_OF = nt.ExternalFunction("trigger_mode", nt.int32(_VP))
DEPLOY_TICK_OF = nt.ExternalFunction("trigger_deploy_tick", nt.int64(_VP))

_DEPLOY_COMMANDED = 4


@cache
def load_c_library() -> str:
    """Build the release library if needed and make its symbols known to numba's linker
    (once per process); returns its path."""
    import llvmlite.binding as llvm

    lib = library()  # checks the structures against the unit's sizes
    llvm.load_library_permanently(lib._name)
    return str(lib._name)


def params_values(p: Params) -> np.ndarray:
    """The values of ``trigger_params_from_values`` (Params' fields in order; enums as
    their codes), numba-compatible (``literal_unroll`` cannot cast an IntEnum)."""
    v = np.empty(PARAMS_VALUES)
    v[0] = p.sample_rate_hz
    v[1] = p.sample_period_s
    v[2] = p.n_channels
    v[3] = p.valid_min_mps2
    v[4] = p.valid_max_mps2
    v[5] = p.stuck_ticks
    v[6] = p.disagree_abs_mps2
    v[7] = p.disagree_fraction
    v[8] = p.disagree_ticks
    v[9] = p.filter_kind + 0
    v[10] = p.filter_length
    v[11] = p.filter_alpha
    v[12] = p.onset_threshold_mps2
    v[13] = p.onset_ticks
    v[14] = p.peak_persistence_ticks
    v[15] = p.peak_hysteresis_fraction
    v[16] = p.peak_confirm_ticks
    v[17] = p.min_peak_mps2
    v[18] = p.rise_margin_fraction
    v[19] = p.deploy_ratio
    v[20] = p.aoa_bias
    v[21] = p.deploy_threshold_factor
    v[22] = p.deploy_vote_m
    v[23] = p.deploy_vote_n
    v[24] = p.backup_delay_ticks
    v[25] = p.backup_kind + 0
    v[26] = p.backup_after_peak_ticks
    v[27] = p.backup_velocity_loss_mps
    v[28] = p.arm_timeout_ticks
    v[29] = p.peak_window_min_ticks
    v[30] = p.peak_window_max_ticks
    v[31] = p.peak_velocity_loss_min_mps
    v[32] = p.peak_velocity_loss_max_mps
    return v


class COnboardComputer(NamedTuple):
    """The C trigger's state and parameters (its own layouts), its output and telemetry
    rows, and how many events it has logged."""

    state: np.ndarray
    params: np.ndarray
    out: np.ndarray
    tel: np.ndarray
    events: int


def c_onboard_computer(params: Params) -> COnboardComputer:
    """A C trigger at power-on (``trigger_init``)."""
    state = np.zeros(STATE_WORDS)
    cparams = np.zeros(PARAMS_WORDS)
    values = params_values(params)
    PARAMS_FROM_VALUES(values.ctypes.data, cparams.ctypes.data)
    INIT(state.ctypes.data, cparams.ctypes.data)
    return COnboardComputer(state=state, params=cparams, out=np.zeros(4, np.int64),
                            tel=np.zeros(TELEMETRY_VALUES), events=0)


def c_telemetry_now(fc: COnboardComputer) -> Telemetry:
    """The C trigger's telemetry frame now."""
    TELEMETRY_VALUES_OF(fc.state.ctypes.data, fc.params.ctypes.data, fc.tel.ctypes.data)
    return telemetry_from_values(fc.tel)


def c_computer_tick(fc: COnboardComputer, k: int, state: TrajectoryState, aero: AeroConditions,
                    opts: FlightOptions) -> COnboardComputer:
    """Nothing happens on board between frames."""
    return fc


def c_computer_skip(fc: COnboardComputer, k: int) -> COnboardComputer:
    """A dropped frame: the trigger does not run this tick."""
    return fc


def c_computer_frame(fc: COnboardComputer, k: int, acc: tuple[float, float, float],
                     valid: tuple[bool, bool, bool], sat: tuple[bool, bool, bool],
                     commands: np.ndarray, ci: int, event_log: np.ndarray,
                     p: Params) -> tuple[COnboardComputer, int]:
    """The commands due by ``k``, then one ``trigger_step`` on the sample (as
    :func:`sim.closedloop.onboard.computer_frame` with the reference)."""
    n_events = fc.events
    while ci < commands.shape[0] and commands[ci, 0] <= k:
        if COMMAND_VALUES(fc.state.ctypes.data, fc.params.ctypes.data, k, commands[ci, 1],
                          fc.out.ctypes.data) != 0:
            raise RuntimeError("flightsw/c: trigger_command made a transition not in the table")
        if fc.out[3] != 0:
            n_events = log_event(event_log, n_events, k, fc.out[3], c_telemetry_now(fc))
        ci += 1
    flags = ((1 if valid[0] else 0) | (2 if valid[1] else 0) | (4 if valid[2] else 0)
             | (8 if sat[0] else 0) | (16 if sat[1] else 0) | (32 if sat[2] else 0))
    if STEP_VALUES(fc.state.ctypes.data, fc.params.ctypes.data, k, acc[0], acc[1], acc[2],
                   flags, fc.out.ctypes.data) != 0:
        raise RuntimeError("flightsw/c: trigger_step made a transition not in the table")
    if fc.out[3] != 0:
        n_events = log_event(event_log, n_events, k, fc.out[3], c_telemetry_now(fc))
    return COnboardComputer(state=fc.state, params=fc.params, out=fc.out, tel=fc.tel,
                            events=n_events), ci


def c_computer_deployed(fc: COnboardComputer) -> bool:
    """The trigger is in DEPLOY_COMMANDED."""
    return MODE_OF(fc.state.ctypes.data) == _DEPLOY_COMMANDED


def c_computer_deploy_tick(fc: COnboardComputer, k: int) -> int:
    """The trigger's own deploy tick."""
    return DEPLOY_TICK_OF(fc.state.ctypes.data)


def c_computer_peak(fc: COnboardComputer, p: Params) -> float:
    """The peak the trigger holds, m/s^2."""
    return c_telemetry_now(fc).peak_mps2


def c_computer_readout(fc: COnboardComputer, p: Params) -> Readout:
    """Reading, filtered value, peak, threshold and mode for the history."""
    return readout_of(c_telemetry_now(fc))


def c_computer_summary(fc: COnboardComputer, p: Params) -> ComputerSummary:
    """The trigger's reason, mode, faults and counters at the end, and the events logged."""
    return ComputerSummary(trigger=summary_of(c_telemetry_now(fc)), events_logged=fc.events)


#: The on-board computer's hooks with the C trigger.
C_ONBOARD = Computer(tick=c_computer_tick, skip=c_computer_skip, frame=c_computer_frame,
                     deployed=c_computer_deployed, deploy_tick=c_computer_deploy_tick,
                     peak=c_computer_peak, readout=c_computer_readout,
                     summary=c_computer_summary)

"""Flight software: the peak-hold parachute deployment trigger.

Pure and standard-library only (no I/O, no clock, no randomness)::

    params       = build_params({...})              # validated parameter table
    state        = initial_state(params)
    state, resp  = handle_command(state, Command(tick, CommandId.ARM), params)
    state, out   = step(state, Inputs(tick, accel, valid, saturated), params)

See :mod:`flightsw.trigger` and :mod:`flightsw.parameters`.
"""

from flightsw.design import DeployRatioDesign, design_deploy_ratio
from flightsw.parameters import (
    PARAMETERS,
    BackupKind,
    FilterKind,
    Parameter,
    ParameterError,
    Params,
    build_params,
    default_values,
    seconds_to_ticks,
    set_parameter,
)
from flightsw.trigger import (
    EVENTS,
    TRANSITIONS,
    ChannelHealth,
    Command,
    CommandId,
    CommandResponse,
    CommandResult,
    DeployReason,
    EventId,
    Fault,
    Inputs,
    Mode,
    Outputs,
    Readout,
    Severity,
    State,
    Summary,
    Telemetry,
    event_ids,
    fault_names,
    format_event,
    handle_command,
    initial_state,
    readout,
    step,
    summary,
    telemetry,
)

__all__ = [
    "EVENTS", "PARAMETERS", "TRANSITIONS", "BackupKind", "ChannelHealth", "Command",
    "CommandId", "CommandResponse", "CommandResult", "DeployRatioDesign", "DeployReason",
    "EventId", "Fault", "FilterKind", "Inputs", "Mode", "Outputs", "Parameter",
    "ParameterError", "Params",
    "Readout", "Severity", "State", "Summary", "Telemetry", "build_params", "default_values",
    "design_deploy_ratio", "event_ids", "fault_names", "format_event", "handle_command",
    "initial_state",
    "readout", "seconds_to_ticks", "set_parameter", "step", "summary", "telemetry",
]

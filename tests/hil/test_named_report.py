"""``chute fsw --json``'s report names its codes (deploy reason, mode, faults, events),
each code beside its name, and the SIL merge reads the named report back exactly."""

from __future__ import annotations

from hilkit import arm, sensor

from flightsw.trigger import DeployReason, EventId, Mode, Severity, fault_names
from hil.flight_computer import FlightComputer, named_report, summary_codes


def flown(pulse: list[float]) -> FlightComputer:
    """A flight computer armed and fed a deceleration pulse on its three channels."""
    core = FlightComputer({})
    core.handle(arm())
    for tick, x in enumerate(pulse):
        for c in range(3):
            core.handle(sensor(tick * 10_000, x, c))
    return core


def test_names_with_their_codes_beside_them() -> None:
    # rise to 300 m/s^2, fall to nothing: entry, peak, and a deploy by the ratio
    pulse = [0.0] * 120 + [3.0 * k for k in range(100)] + [300.0 - 2.0 * k for k in range(150)]
    core = flown(pulse)
    raw = core.report()
    named = named_report(raw, core.params.sample_rate_hz)
    assert named["deploy_reason"] == DeployReason(raw["deploy_reason"]).name.lower()
    assert named["deploy_reason_code"] == raw["deploy_reason"]
    assert named["final_mode"] == Mode(raw["final_mode"]).name.lower()
    assert named["final_mode_code"] == raw["final_mode"] == int(Mode.DEPLOY_COMMANDED)
    assert named["deploy_reason"] == "ratio"
    # this pulse peaks earlier than the default window expects: two latched window faults
    assert named["faults"] == ["TIME_WINDOW", "VELOCITY_WINDOW"]
    assert named["faults"] == fault_names(raw["faults"])
    assert named["faults_mask"] == raw["faults"]
    names = [e["name"] for e in named["events"]]
    assert names[0] == EventId.ARMED.name and names[-1] == EventId.DEPLOY_RATIO.name
    assert {e["severity"] for e in named["events"]} <= {s.name for s in Severity}
    assert named["event_log"] == raw["event_log"]  # the raw rows stay for the logs
    # the merge reads the same integers from either form
    assert summary_codes(named) == summary_codes(raw)
    assert summary_codes(raw)["deploy_reason"] == int(DeployReason.RATIO)


def test_a_latched_fault_is_named() -> None:
    core = flown([0.0] * 150 + [-50.0] * 300)  # decelerations of the wrong sign
    named = named_report(core.report(), core.params.sample_rate_hz)
    assert "SIGN" in named["faults"] and named["faults_mask"] != 0

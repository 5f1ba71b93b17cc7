"""Drive the flight software by hand: time is passed in, one tick at a time."""

from __future__ import annotations

from collections.abc import Iterable

from flightsw import (
    Command,
    CommandId,
    EventId,
    Inputs,
    Outputs,
    Params,
    State,
    build_params,
    event_ids,
    handle_command,
    initial_state,
    step,
)

OK3 = (True, True, True)
NO3 = (False, False, False)

#: Small, easy-to-count ticks: 10 Hz, no filter, short persistences.
SMALL = {
    "sample_rate_hz": 10.0, "filter_kind": "none", "filter_length": 1,
    "onset_threshold_mps2": 10.0, "onset_time_s": 0.3, "peak_persistence_s": 0.1,
    "peak_hysteresis_fraction": 0.1, "peak_confirm_time_s": 0.2, "min_peak_mps2": 50.0,
    "deploy_ratio": 0.5, "aoa_bias": 0.0, "deploy_vote_m": 2, "deploy_vote_n": 3,
    "backup_delay_s": 100.0, "arm_timeout_s": 200.0, "stuck_time_s": 0.5,
    "disagree_time_s": 0.3, "peak_window_min_s": 0.0, "peak_window_max_s": 1000.0,
    "peak_velocity_loss_min_fraction": 0.0, "peak_velocity_loss_max_fraction": 2.0,
}


def small_params(**changes: object) -> Params:
    """:data:`SMALL` with changes."""
    return build_params({**SMALL, **changes})


def sample(tick: int, value: float, valid: tuple[bool, bool, bool] = OK3,
           saturated: tuple[bool, bool, bool] = NO3) -> Inputs:
    """The same reading on all three channels."""
    return Inputs(tick, (value, value, value), valid, saturated)


class Driver:
    """A trigger under test with its event history."""

    def __init__(self, params: Params, arm_at: int | None = 0) -> None:
        self.params = params
        self.state: State = initial_state(params)
        self.tick = -1
        self.history: list[tuple[int, EventId]] = []
        self.out: Outputs | None = None
        if arm_at is not None:
            self.command(CommandId.ARM, arm_at)

    def command(self, cmd: CommandId, tick: int | None = None):
        t = self.tick + 1 if tick is None else tick
        self.state, resp = handle_command(self.state, Command(t, int(cmd)), self.params)
        self.history += [(t, e) for e in event_ids(resp.events)]
        return resp

    def feed(self, values: Iterable[float], **kw: object) -> Outputs:
        for v in values:
            self.tick += 1
            self.state, self.out = step(self.state, sample(self.tick, v, **kw), self.params)
            self.history += [(self.tick, e) for e in event_ids(self.out.events)]
        assert self.out is not None
        return self.out

    def feed_inputs(self, inputs: Iterable[Inputs]) -> None:
        for i in inputs:
            self.tick = i.tick
            self.state, self.out = step(self.state, i, self.params)
            self.history += [(i.tick, e) for e in event_ids(self.out.events)]

    def ticks_of(self, event: EventId) -> list[int]:
        return [t for t, e in self.history if e == event]


def entered(**changes: object) -> Driver:
    """Armed at tick 0, then :data:`SMALL`'s 0.3 s onset above its 10 m/s^2 threshold:
    entry detected (at tick 2 at 10 Hz)."""
    from flightsw import Mode

    d = Driver(small_params(**changes))
    d.feed([20.0] * round(0.3 * d.params.sample_rate_hz))
    assert d.state.mode == Mode.ENTRY_DETECTED
    return d


def peaked(**changes: object) -> Driver:
    """:func:`entered`, a held peak of 100 m/s^2 (one-tick persistence), a confirmed
    fall: peak passed."""
    from flightsw import Mode

    d = entered(**changes)
    d.feed([60.0, 100.0, 100.0, 80.0, 80.0])
    assert d.state.mode == Mode.PEAK_PASSED and d.state.peak.held_peak_mps2 == 100.0
    return d


def examples(n: int) -> int:
    """A property test's example count: ``n``, or a fifth of it under ``make mutation``
    (``CHUTE_MUTATION=1``), where every surviving mutant runs every covering test; fewer
    examples can only let more mutants survive, so the score stays conservative."""
    import os

    return max(10, n // 5) if os.environ.get("CHUTE_MUTATION") else n

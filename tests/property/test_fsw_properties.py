"""Invariants of the trigger over random input streams (hypothesis)."""

from __future__ import annotations

import math

from fswkit import SMALL, Driver, examples, small_params
from hypothesis import given, settings
from hypothesis import strategies as st

from flightsw import EVENTS, DeployReason, EventId, Fault, Inputs, Mode, initial_state, step

values = st.one_of(
    st.floats(-50.0, 300.0, allow_nan=False),
    st.just(math.nan), st.just(math.inf), st.just(5000.0),
)
frames = st.tuples(
    st.tuples(values, values, values),
    st.tuples(st.booleans(), st.booleans(), st.booleans()),
    st.tuples(st.booleans(), st.booleans(), st.booleans()),
)
filters = st.sampled_from([("none", 1), ("boxcar", 3), ("median", 3), ("median", 4),
                           ("first_order", 1)])


def profile(n: int, peak: float) -> list[float]:
    """A rise and fall through every threshold (a triangular pulse)."""
    half = n // 2
    return [peak * (i / half if i <= half else max(0.0, (n - i) / half)) for i in range(n)]


def streams() -> st.SearchStrategy:
    clean = st.lists(st.floats(0.0, 300.0), min_size=5, max_size=60)
    noisy = st.lists(frames, min_size=1, max_size=80)
    return st.tuples(clean, noisy, filters)


def drive(clean: list[float], noisy: list, kind: tuple[str, int], **changes: object) -> Driver:
    d = Driver(small_params(filter_kind=kind[0], filter_length=kind[1], **changes))
    d.feed(profile(40, 150.0) + clean)
    for acc, valid, sat in noisy:
        d.tick += 1
        d.feed_inputs([Inputs(d.tick, acc, valid, sat)])
    return d


@settings(max_examples=examples(150))
@given(streams())
def test_deploy_is_latched_and_never_before_peak_except_backup(data) -> None:
    clean, noisy, kind = data
    d = Driver(small_params(filter_kind=kind[0], filter_length=kind[1], backup_delay_s=4.0))
    deployed_at = None
    inputs = [Inputs(i, (v, v, v), (True,) * 3, (False,) * 3)
              for i, v in enumerate(profile(40, 150.0) + clean)]
    inputs += [Inputs(len(inputs) + j, *f) for j, f in enumerate(noisy)]
    for i in inputs:
        d.feed_inputs([i])
        if deployed_at is not None:
            assert d.out.deploy and d.state.deploy_tick == deployed_at
        elif d.out.deploy:
            deployed_at = d.state.deploy_tick
    if deployed_at is not None and d.state.deploy_reason == DeployReason.RATIO:
        peaks = d.ticks_of(EventId.PEAK_PASSED)
        assert peaks and peaks[0] < deployed_at


def test_every_fault_is_latched_by_exactly_one_event() -> None:
    latching = [spec.fault for spec in EVENTS.values() if spec.fault is not None]
    assert sorted(latching) == sorted(Fault)


@settings(max_examples=examples(150))
@given(streams(), st.sampled_from([{}, {"n_channels": 2}, {"n_channels": 1}]))
def test_a_fault_is_latched_exactly_when_its_event_was_raised_since_arming(data, changes) -> None:
    clean, noisy, kind = data
    d = drive(clean, noisy, kind, **changes)
    raised = {e for _, e in d.history}  # armed once, at tick 0
    latched = {f for f in Fault if d.state.faults & (1 << f)}
    assert latched == {EVENTS[e].fault for e in raised if EVENTS[e].fault is not None}


@settings(max_examples=examples(150))
@given(streams())
def test_invalid_samples_change_only_counters(data) -> None:
    clean, noisy, kind = data
    d = drive(clean, noisy, kind)
    before = d.state
    after, out = step(before, Inputs(d.tick + 1, (math.nan, 1.0, 2.0), (True, False, False),
                                     (False, False, False)), d.params)
    counters = {"tick", "faults", "channels", "quality"}
    for name in before._fields:
        if name not in counters:
            assert repr(getattr(after, name)) == repr(getattr(before, name)), name
    for name in before.quality._fields:  # of data quality, only its counters and flags move
        if name not in ("invalid_samples", "sample_ok", "saturated"):
            assert repr(getattr(after.quality, name)) == repr(getattr(before.quality, name)), name
    for name in ("last_mps2", "same_ticks", "disagree_ticks", "in_service", "stale",
                 "pair_disagree_ticks"):
        assert getattr(after.channels, name) == getattr(before.channels, name), name
    assert after.quality.invalid_samples == before.quality.invalid_samples + 1
    assert out.mode == before.mode


@settings(max_examples=examples(150))
@given(streams(), st.sampled_from([(10.0, 0.1), (10.0, 0.3), (10.0, 0.5), (20.0, 0.6),
                                    (16.0, 1.0)]))
def test_held_peak_is_the_largest_value_sustained_over_the_persistence_window(
        data, window: tuple[float, float]) -> None:
    # an oracle from the trigger's own filtered output and data-quality flags: the held
    # peak is the running maximum, since entry, of the minimum over every window of
    # P consecutive usable samples; saturation restarts the window, a gap does not
    clean, noisy, kind = data
    rate, persistence_s = window  # 1, 3, 5, 12 and 16 (the ring's whole length) ticks
    d = Driver(small_params(filter_kind=kind[0], filter_length=kind[1], sample_rate_hz=rate,
                            peak_persistence_s=persistence_s))
    width = d.params.peak_persistence_ticks
    inputs = [Inputs(i, (v, v, v), (True,) * 3, (False,) * 3)
              for i, v in enumerate(profile(40, 150.0) + clean)]
    inputs += [Inputs(len(inputs) + j, *f) for j, f in enumerate(noisy)]
    run: list[float] = []
    expected = 0.0
    for i in inputs:
        tracking = d.state.mode in (Mode.ENTRY_DETECTED, Mode.PEAK_PASSED)
        d.feed_inputs([i])
        if not tracking:
            continue
        if d.state.quality.sample_ok:
            run.append(d.state.filter.filtered_mps2)
            if len(run) >= width:
                expected = max(expected, min(run[-width:]))
        elif d.state.quality.saturated:
            run = []
        assert d.state.peak.held_peak_mps2 == expected
    assert d.ticks_of(EventId.ENTRY_DETECTED)  # the pulse always crosses the onset


@settings(max_examples=examples(100))
@given(streams(), st.integers(1, 10**6))
def test_the_trigger_keeps_time_from_arming_not_from_tick_zero(data, shift: int) -> None:
    # the same stream armed later, at tick `shift`, decides the same things `shift`
    # ticks later: timers, windows and persistence count from arming and entry
    clean, noisy, kind = data
    params = small_params(filter_kind=kind[0], filter_length=kind[1], backup_delay_s=4.0,
                          arm_timeout_s=3.0, peak_window_min_s=1.0, peak_window_max_s=2.5)
    frames = [((v, v, v), (True,) * 3, (False,) * 3) for v in profile(40, 150.0) + clean]
    frames += noisy
    runs = []
    for offset in (0, shift):
        d = Driver(params, arm_at=offset)
        d.feed_inputs([Inputs(offset + j, *f) for j, f in enumerate(frames)])
        s = d.state
        runs.append(([(t - offset, e) for t, e in d.history], s.mode, s.deploy_reason,
                     s.deploy_tick - offset if s.deploy_tick >= 0 else -1, s.faults,
                     s.peak.held_peak_mps2, s.peak.velocity_loss_mps))
    assert runs[0] == runs[1]


@settings(max_examples=examples(150))
@given(st.lists(st.floats(-SMALL["onset_threshold_mps2"], SMALL["onset_threshold_mps2"]),
                min_size=1, max_size=300), filters)
def test_noise_below_the_onset_threshold_never_detects_entry(noise, kind) -> None:
    d = Driver(small_params(filter_kind=kind[0], filter_length=kind[1]))
    d.feed(noise)
    assert not d.ticks_of(EventId.ENTRY_DETECTED)
    assert d.state.mode == Mode.ARMED


def test_initial_state_is_safe_and_empty() -> None:
    s = initial_state(small_params())
    assert s.mode == Mode.SAFE and s.peak.held_peak_mps2 == 0.0 and s.tick == -1


def test_fault_bits_give_each_event_the_bit_of_the_fault_it_latches() -> None:
    from flightsw.trigger import fault_bits

    bits = fault_bits(EVENTS)
    assert len(bits) == max(EventId) + 1 and bits[0] == 0
    for e in EventId:
        fault = EVENTS[e].fault
        assert bits[e] == (0 if fault is None else 1 << fault), e.name

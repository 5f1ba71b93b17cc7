"""Parameter table, validation, refusal after arming, docs, and the design helper."""

from __future__ import annotations

from pathlib import Path

import pytest

from flightsw import PARAMETERS, ParameterError, build_params, default_values, set_parameter
from flightsw.design import deceleration_ratio, design_deploy_ratio, post_peak_velocity_ratio
from sim.fsw_config import parameters_markdown
from sim.physics.allen_eggers import velocity_ratios

REPO = Path(__file__).resolve().parents[2]


def test_defaults_build_and_durations_become_ticks() -> None:
    p = build_params()
    assert p.onset_ticks == 10 and p.peak_persistence_ticks == 15
    assert p.backup_delay_ticks == 2500 and p.deploy_threshold_factor == pytest.approx(0.1176)


@pytest.mark.parametrize(("seconds", "up", "down"), [
    (0.105, 11, 10),  # between ticks: a duration rounds up, a window's early edge down
    (0.3, 30, 30),  # 0.3 * 100 = 30.000000000000004: a whole number, either way
    (0.0, 1, 0),  # no time: a duration is still one tick; a window may open at once
])
def test_durations_round_up_and_early_window_edges_down(seconds: float, up: int,
                                                         down: int) -> None:
    from flightsw import seconds_to_ticks

    assert seconds_to_ticks(seconds, 100.0, round_up=True, minimum=1) == up
    assert seconds_to_ticks(seconds, 100.0, round_up=False, minimum=0) == down
    if seconds > 0.0:  # through the table: the onset persistence and the window's edge
        p = build_params({"onset_time_s": seconds, "peak_window_min_s": seconds})
        assert (p.onset_ticks, p.peak_window_min_ticks) == (up, down)
    assert build_params({"peak_window_min_s": 0.0}).peak_window_min_ticks == 0


def test_every_problem_is_reported_at_once() -> None:
    with pytest.raises(ParameterError) as info:
        build_params({"deploy_ratio": 12, "onset_threshold_g": 3.0, "n_channels": 2.5,
                      "filter_kind": "kalman", "deploy_vote_m": "3"})
    text = str(info.value)
    assert len(info.value.problems) == 5
    assert "'deploy_ratio' = 12" in text and "(0, 1)" in text and "percentage" in text
    assert "unknown parameter 'onset_threshold_g'" in text and "onset_threshold_mps2" in text
    assert "'n_channels' = 2.5" in text and "'filter_kind' = 'kalman'" in text


def test_cross_checks() -> None:
    with pytest.raises(ParameterError) as info:
        build_params({"onset_threshold_mps2": 200.0, "min_peak_mps2": 150.0,
                      "deploy_vote_m": 6, "deploy_vote_n": 5, "peak_persistence_s": 0.5,
                      "peak_window_min_s": 30.0})
    text = str(info.value)
    for key in ("min_peak_mps2", "deploy_vote_m", "peak_persistence_s", "peak_window_min_s"):
        assert key in text


def test_changes_refused_after_arming() -> None:
    values = default_values()
    new = set_parameter(values, "deploy_ratio", 0.15, armed=False)
    assert new["deploy_ratio"] == 0.15
    assert set_parameter(values, "FSW_RATIO", 0.1, armed=False)["deploy_ratio"] == 0.1
    with pytest.raises(ParameterError, match="refused after arming"):
        set_parameter(values, "deploy_ratio", 0.15, armed=True)
    with pytest.raises(ParameterError, match="out of range"):
        set_parameter(values, "deploy_ratio", 1.5, armed=False)


def test_every_parameter_is_set_by_its_own_id_and_name_alone() -> None:
    # a change by MAVLink id or by name reaches that parameter and no other
    values = default_values()
    for p in PARAMETERS:
        if p.kind == "choice":
            candidates: list[object] = [c for c in p.choices if c != p.default]
        else:
            candidates = [p.maximum, p.minimum, (p.default + p.maximum) / 2,
                          (p.default + p.minimum) / 2]
            if p.kind == "int":
                candidates = [round(c) for c in candidates]
        for key in (p.param_id, p.name):
            for new in candidates:
                if new == p.default:
                    continue
                try:
                    changed = set_parameter(values, key, new, armed=False)
                except ParameterError:
                    continue  # an open end, or a cross-check with the other defaults
                break
            else:
                raise AssertionError(f"no candidate value of {key} was accepted")
            assert {k for k in values if changed[k] != values[k]} == {p.name}, key
            assert changed[p.name] == new, key


def test_docs_parameters_md_is_generated_from_the_table() -> None:
    assert (REPO / "docs" / "parameters.md").read_text() == parameters_markdown()


def test_eq7_inverse_matches_the_physics_core() -> None:
    for r in (0.05, 0.12, 0.5, 0.9):
        assert post_peak_velocity_ratio(r) == pytest.approx(velocity_ratios(r).post_peak,
                                                            rel=1e-12)
        assert deceleration_ratio(post_peak_velocity_ratio(r)) == pytest.approx(r, rel=1e-12)


def test_design_recovers_12_percent_and_bounds_the_velocity() -> None:
    ve = 7620.0
    v12 = velocity_ratios(0.12).post_peak * ve
    d = design_deploy_ratio(v12, ve)
    assert d.deploy_ratio == pytest.approx(0.12, rel=1e-12)
    d = design_deploy_ratio(v12, ve, entry_velocity_uncertainty=0.02, aoa_bias=0.02)
    assert d.deploy_ratio < 0.12 and d.threshold_factor == pytest.approx(d.deploy_ratio * 0.98)
    assert d.deploy_velocity_max_mps == pytest.approx(v12, rel=1e-12)
    assert d.deploy_velocity_min_mps < d.deploy_velocity_nominal_mps < v12
    with pytest.raises(ValueError, match="no post-peak root"):
        design_deploy_ratio(0.7 * ve, ve)


def test_design_bias_is_a_margin_and_never_negative() -> None:
    # a negative bias raises the threshold: read unbiased, the deploy would come faster
    # than V_max, so the bound-keeping design refuses it (the flight parameter takes it)
    ve = 7620.0
    v12 = velocity_ratios(0.12).post_peak * ve
    with pytest.raises(ValueError, match="needs none here"):
        design_deploy_ratio(v12, ve, aoa_bias=-0.05)


def test_a_range_is_written_with_its_open_and_closed_ends_and_unit() -> None:
    by_name = {p.name: p for p in PARAMETERS}
    assert by_name["deploy_ratio"].range_text() == "(0, 1)"  # both ends open, no unit
    assert by_name["peak_persistence_s"].range_text() == "(0, 1] s"
    assert by_name["aoa_bias"].range_text() == "[-0.5, 0.5]"
    assert by_name["valid_min_mps2"].range_text() == "[-10000, 0] m/s^2"
    assert by_name["filter_kind"].range_text() == (
        "one of 'none', 'boxcar', 'first_order', 'median'")


def test_one_problem_is_its_own_message_and_several_are_listed() -> None:
    assert str(ParameterError(["a is wrong"])) == "a is wrong"
    assert str(ParameterError(["a is wrong", "b is wrong"])) == (
        "2 problems:\n  - a is wrong\n  - b is wrong")
    assert ParameterError(["x", "y"]).problems == ["x", "y"]


def test_set_parameter_names_what_it_refuses() -> None:
    values = default_values()
    with pytest.raises(ParameterError) as info:
        set_parameter(values, "FSW_NOPE", 1.0, armed=False)
    assert info.value.problems == ["unknown parameter 'FSW_NOPE'"]
    with pytest.raises(ParameterError) as info:
        set_parameter(values, "deploy_ratio", 0.2, armed=True)
    assert info.value.problems == ["'deploy_ratio': parameter changes are refused after "
                                   "arming (disarm first)"]


def test_the_table_check_at_import_refuses_duplicate_and_long_ids(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import flightsw.parameters as table

    table._check_table()  # the shipped table passes
    first = PARAMETERS[0]
    dup = r"^parameter table: duplicate number or param_id$"
    for bad, text in (((first, first._replace(param_id="FSW_OTHER")), dup),
                      ((first, first._replace(number=99)), dup),
                      ((first._replace(param_id="FSW_" + "X" * 13),),
                       r"^parameter table: a param_id is longer than 16 characters$")):
        monkeypatch.setattr(table, "PARAMETERS", bad)
        with pytest.raises(RuntimeError, match=text):
            table._check_table()
    monkeypatch.setattr(table, "PARAMETERS", (first._replace(param_id="FSW_" + "X" * 12),))
    table._check_table()  # exactly 16 characters is allowed


def problems(values: dict[str, object]) -> list[str]:
    with pytest.raises(ParameterError) as info:
        build_params(values)
    return info.value.problems


def test_each_value_problem_reads_as_written() -> None:
    ratio = "(a/a_max at which to deploy, after the peak)"
    assert problems({"deploy_ratio": "x"}) == ["'deploy_ratio' must be a number (1), got 'x'"]
    assert problems({"deploy_ratio": float("nan")}) == [
        "'deploy_ratio' = nan is not finite; allowed (0, 1)"]
    assert problems({"deploy_vote_m": 2.5}) == [
        "'deploy_vote_m' = 2.5 must be a whole number; allowed [1, 16]"]
    assert problems({"onset_threshold_mps2": -1.0}) == [
        "'onset_threshold_mps2' = -1.0 m/s^2 is out of range; allowed (0, 1000] m/s^2 "
        "(filtered deceleration above this (persistently) is entry)"]
    # a dimensionless fraction given as a percentage gets a hint, over (1, 100] only
    assert problems({"deploy_ratio": 12.0}) == [
        f"'deploy_ratio' = 12.0 (dimensionless) is out of range; allowed (0, 1) (a "
        f"percentage? give 0.12 for 12%) {ratio}"]
    assert "give 1 for 100%" in problems({"deploy_ratio": 100.0})[0]
    for x in (1.0, 100.5, 150.0):
        assert "percentage" not in problems({"deploy_ratio": x})[0], x
    # not for a fraction whose range reaches past 2 (10 may well be meant as 10)
    assert "percentage" not in problems({"rise_margin_fraction": 12.0})[0]
    assert "percentage" in problems({"peak_velocity_loss_max_fraction": 12.0})[0]
    assert problems({"deploy_ration": 0.1}) == [
        "unknown parameter 'deploy_ration' (did you mean 'deploy_ratio', 'deploy_vote_n'?)"]
    assert problems({"peak_window_s": 1.0}) == [
        "unknown parameter 'peak_window_s' (did you mean 'peak_window_min_s', "
        "'peak_window_max_s'?)"]
    assert problems({"zzz": 1.0}) == ["unknown parameter 'zzz'"]


def test_whole_numbers_are_ints_and_the_rest_floats() -> None:
    p = build_params({"deploy_vote_m": 2.0, "deploy_ratio": 1 / 8})
    assert p.deploy_vote_m == 2 and isinstance(p.deploy_vote_m, int)
    assert isinstance(p.deploy_ratio, float)
    assert build_params({"deploy_vote_n": 7.0}).deploy_vote_n == 7


def test_a_long_integer_is_shown_by_its_digits() -> None:
    from flightsw.parameters import shown

    assert shown(10**30 - 1) == repr(10**30 - 1)  # 30 digits: as it is
    assert shown(10**30) == "an integer of 31 digits"
    assert shown(-(10**30)) == "a negative integer of 31 digits"
    assert shown(7 * 10**400) == "an integer of 401 digits"
    # past Python's 4,300-digit conversion limit, counted by the logarithm
    assert shown(10**5000) == "an integer of 5001 digits"
    assert shown(-(10**5000)) == "a negative integer of 5001 digits"
    assert shown(True) == "True" and shown(1.5e300) == "1.5e+300"


@pytest.mark.parametrize("value", [10**400, -(10**400), 10**30])
def test_an_integer_beyond_a_float_is_out_of_range_not_an_error(value: int) -> None:
    with pytest.raises(ParameterError) as err:
        build_params({"n_channels": value, "deploy_ratio": value})
    text = str(err.value)
    assert "'n_channels' = " in text and "'deploy_ratio' = " in text
    assert "integer of" in text and "is out of range" in text


def test_the_percentage_hint_is_for_ratios_written_as_percents() -> None:
    with pytest.raises(ParameterError, match=r"a percentage\? give 0.015 for 1.5%"):
        build_params({"deploy_ratio": 1.5})
    # an int parameter keeps its type
    assert isinstance(build_params({"deploy_vote_n": 7.0}).deploy_vote_n, int)

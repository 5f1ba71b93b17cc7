"""Campaign dispersions as parsed and drawn: every parameter of a spread given in any
unit becomes the same spread in the results column's unit, and every problem of a
[dispersions] table is named at once."""

from __future__ import annotations

import math
import statistics
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.campaign.spec import load_campaign, run_inputs, truncated_normal_ppf
from sim.config import ConfigError
from sim.units import FT_M, SLUG_FT2_KG_M2

RUNS = 4000


def campaign(tmp_path: Path, dispersions: str, runs: int = RUNS) -> Path:
    path = tmp_path / "c.toml"
    path.write_text(f'scenario = "nominal"\nruns = {runs}\nseed = 7\n\n[dispersions]\n'
                    f"{dispersions}\n")
    return path


# key, its mean and std in the key's unit, the column, the column's value of one key unit
SPREADS = [
    ("entry_altitude_km", 330.0, 2.0, "entry_altitude_m", 1000.0),
    ("entry_altitude_ft", 1.0e6, 5000.0, "entry_altitude_m", FT_M),
    ("entry_velocity_fps", 25000.0, 50.0, "entry_velocity_mps", FT_M),
    ("entry_flight_path_angle_rad", -1.0, 0.005, "entry_flight_path_angle_deg",
     180.0 / math.pi),
    ("aoa_amplitude_rad", 0.2, 0.02, "aoa_amplitude_deg", 180.0 / math.pi),
    ("accel_bias_fps2", 0.0, 0.5, "accel_bias_mps2_ch1", FT_M),
    ("accel_noise_density_ug_rthz", 200.0, 20.0, "accel_noise_density_mps2_rthz_ch2",
     9.80665e-6),
    ("m_over_cda_slug_ft2", 0.2, 0.01, "m_over_cda_kg_m2", SLUG_FT2_KG_M2),
]


@pytest.mark.parametrize(("key", "mean", "std", "column", "per_unit"), SPREADS,
                         ids=[s[0] for s in SPREADS])
def test_a_normal_spread_in_any_unit_is_the_same_spread_in_the_column_unit(
        tmp_path: Path, key: str, mean: float, std: float, column: str,
        per_unit: float) -> None:
    spec = load_campaign(campaign(tmp_path, f'{key} = {{ distribution = "normal", '
                                            f"mean = {mean!r}, std = {std!r} }}"))
    (d,) = spec.dispersions
    assert d.column == column.rsplit("_ch", 1)[0]
    assert key.startswith(f"{d.quantity}_") and column.startswith(d.quantity)
    assert d.params["mean"] == pytest.approx(mean * per_unit, rel=1e-12)
    assert d.params["std"] == pytest.approx(std * per_unit, rel=1e-12)
    draws = [run_inputs(spec, r)[column] for r in range(RUNS)]
    # sampling error of the mean 1.6%, of the std 1.1% of std at 4000 draws: 4 sigma
    assert statistics.fmean(draws) == pytest.approx(mean * per_unit,
                                                    abs=4 * std * per_unit / RUNS ** 0.5)
    assert statistics.stdev(draws) == pytest.approx(std * per_unit, rel=0.045)


def test_a_truncated_normal_in_kilometres_is_bounded_in_metres(tmp_path: Path) -> None:
    spec = load_campaign(campaign(tmp_path, 'entry_altitude_km = { distribution = '
                                            '"truncated_normal", mean = 330.0, std = 2.0, '
                                            "low = 328.0, high = 331.0 }", runs=2000))
    (d,) = spec.dispersions
    assert (d.params["low"], d.params["high"], d.params["std"]) == (328000.0, 331000.0, 2000.0)
    draws = [run_inputs(spec, r)["entry_altitude_m"] for r in range(2000)]
    assert 328000.0 <= min(draws) < 328100.0 and 330900.0 < max(draws) <= 331000.0


def test_uniform_and_choice_values_are_converted_too(tmp_path: Path) -> None:
    spec = load_campaign(campaign(
        tmp_path, 'entry_velocity_fps = { distribution = "uniform", low = 24000.0, '
                  "high = 26000.0 }\n"
                  'aoa_amplitude_rad = { distribution = "choice", values = [0.0, 0.1], '
                  "weights = [1, 3] }\n"
                  "entry_altitude_km = 320.0", runs=400))
    by_key = {d.key: d for d in spec.dispersions}
    assert by_key["entry_velocity_fps"].params == {"low": 24000.0 * FT_M,
                                                   "high": 26000.0 * FT_M}
    assert by_key["aoa_amplitude_rad"].params["values"] == [0.0, math.degrees(0.1)]
    assert by_key["aoa_amplitude_rad"].params["weights"] == [0.25, 0.75]
    rows = [run_inputs(spec, r) for r in range(400)]
    assert {r["entry_altitude_m"] for r in rows} == {320000.0}
    assert all(24000.0 * FT_M <= r["entry_velocity_mps"] <= 26000.0 * FT_M for r in rows)
    share = sum(r["aoa_amplitude_deg"] > 0 for r in rows) / 400
    assert share == pytest.approx(0.75, abs=0.1)  # 4.6 sigma at 400 draws


def test_every_problem_of_a_dispersions_table_is_named_at_once(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as info:
        load_campaign(campaign(tmp_path, "\n".join([
            'entry_altitude_furlong = { distribution = "normal", mean = 1.0, std = 1.0 }',
            'entry_velocity_mps = { distribution = "normal", mean = 7000.0, std = 0.0 }',
            'entry_flight_path_angle_deg = { distribution = "uniform", low = -50.0, '
            "high = -60.0 }",
            'lift_to_drag = { distribution = "gaussian", mean = 0.0 }',
            'density_scale = { distribution = "normal", mean = 1.0 }',
            'atmosphere = { distribution = "choice", values = ["G", "Q"] }',
            '"fsw.no_such" = { distribution = "fixed", value = 1 }',
        ])))
    problems = info.value.problems
    for text in ("entry_altitude_furlong: unknown quantity", "entry_velocity_mps: std must be > 0",
                 "entry_flight_path_angle_deg: needs low < high",
                 "lift_to_drag: distribution = 'gaussian'",
                 "density_scale: a normal distribution needs std",
                 "atmosphere: unknown atmospheres ['Q']",
                 "unknown flight-software parameter 'no_such'"):
        assert sum(text in p for p in problems) == 1, (text, problems)


def test_a_per_channel_quantity_is_drawn_independently_for_each_channel(
        tmp_path: Path) -> None:
    spec = load_campaign(campaign(tmp_path, 'accel_bias_mps2 = { distribution = "normal", '
                                            "mean = 0.0, std = 0.2 }"))
    rows = [run_inputs(spec, r) for r in range(RUNS)]
    chans = [[r[f"accel_bias_mps2_ch{c}"] for r in rows] for c in range(3)]
    for a, b in ((0, 1), (0, 2), (1, 2)):
        # uncorrelated draws: |r| < 4 / sqrt(n) = 0.063 but for a 6e-5 chance
        assert abs(statistics.correlation(chans[a], chans[b])) < 4 / RUNS ** 0.5
    for c in range(3):
        assert statistics.stdev(chans[c]) == pytest.approx(0.2, rel=0.045)


@settings(max_examples=300, deadline=None)
@given(mean=st.floats(-100, 100), std=st.floats(1e-3, 10), a=st.floats(-40, 40),
       width=st.floats(1e-3, 40), u=st.floats(0, 1), side=st.sampled_from([-1, 1]))
def test_truncated_normal_matches_scipy_in_either_tail(mean: float, std: float, a: float,
                                                       width: float, u: float,
                                                       side: int) -> None:
    from scipy.stats import truncnorm

    za = a * side if side > 0 else -(a + width)
    lo, hi = mean + std * za, mean + std * (za + width)
    want = truncnorm.ppf(u, (lo - mean) / std, (hi - mean) / std, loc=mean, scale=std)
    got = truncated_normal_ppf(u, mean, std, lo, hi)
    assert lo <= got <= hi
    # z to 1e-7 of its size: scipy's own inverse, in the far tail, is no finer
    assert got == pytest.approx(want, rel=1e-8, abs=1e-7 * std * max(1.0, abs(za) + width))


def test_the_ppf_ends_are_the_bounds() -> None:
    assert truncated_normal_ppf(0.0, 0.0, 1.0, -1.0, 2.0) == -1.0
    assert truncated_normal_ppf(1.0, 0.0, 1.0, -1.0, 2.0) == 2.0
    assert truncated_normal_ppf(0.5, 0.0, 1.0, -1.0, 1.0) == pytest.approx(0.0, abs=1e-15)


GP = ('density_perturbation = {{ distribution = "gaussian_process", '
      "sigma_table_{u} = [[0, 0.05], [{top}, 0.10]], correlation_length_{u} = {length}{ref} }}")


@pytest.mark.parametrize(("unit", "per_m"), [("km", 1000.0), ("m", 1.0), ("ft", FT_M)])
def test_a_density_perturbation_table_in_any_length_unit_is_read_in_metres(
        tmp_path: Path, unit: str, per_m: float) -> None:
    top, length, ref = 340e3 / per_m, 10e3 / per_m, 40e3 / per_m
    spec = load_campaign(campaign(tmp_path, GP.format(
        u=unit, top=top, length=length, ref=f", reference_altitude_{unit} = {ref}"), runs=4))
    (d,) = spec.dispersions
    model = d.params["model"]
    assert model.altitudes_m == pytest.approx((0.0, 340e3), rel=1e-12)
    assert model.sigma == (0.05, 0.10)
    assert model.correlation_length_m == pytest.approx(10e3, rel=1e-12)
    assert d.params["reference_altitude_m"] == pytest.approx(40e3, rel=1e-12)
    assert (d.column, d.per_channel) == ("density_perturbation", False)


def test_every_problem_of_a_density_perturbation_is_named(tmp_path: Path) -> None:
    table = ('density_perturbation = { distribution = "gaussian_process", '
             "sigma_table_km = [[0, 0.05], [10, 0.3], [5, -0.1]], sigma_table_m = [[0, 0.1]], "
             'correlation_length_km = 0.0, reference_altitude_km = "high", shape = 2 }')
    with pytest.raises(ConfigError) as info:
        load_campaign(campaign(tmp_path, table))
    text = "\n".join(info.value.problems)
    for part in ("[dispersions] density_perturbation: sigma_table is given twice "
                 "(sigma_table_km, sigma_table_m)",
                 "unknown key 'shape'", "correlation_length = 0.0 must be a finite number > 0",
                 "reference_altitude = 'high' is not a finite number"):
        assert part in text, part
    for body, part in (
            ("sigma_table_km = [[0, 0.05]], correlation_length_km = 1",
             "at least two [altitude, sigma] rows"),
            ("sigma_table_km = [[0, 0.05], [10, 0.3], [5, 0.1]], correlation_length_km = 1",
             "strictly increasing"),
            ("sigma_table_km = [[0, 0.05], [10, 0.6]], correlation_length_km = 1",
             "sigma values [0.6] are outside [0, 0.5]"),
            ("sigma_table_km = [[0, 0.05], [340, 0.1]]", "needs correlation_length_<m|km|ft>"),
            ("correlation_length_km = 1", "needs sigma_table_<m|km|ft>"),
            ("sigma_table_km = [[0, 0.05], [340, 0.1]], correlation_length_m = 0.001",
             "too short for the table's span")):
        with pytest.raises(ConfigError) as info:
            load_campaign(campaign(tmp_path, 'density_perturbation = { distribution = '
                                             f'"gaussian_process", {body} }}'))
        assert any(part in p for p in info.value.problems), (part, info.value.problems)
    with pytest.raises(ConfigError, match='needs a table with distribution = "lognormal_process"'):
        load_campaign(campaign(tmp_path, 'density_perturbation = { distribution = "normal" }'))


def problems_of(tmp_path: Path, dispersions: str) -> list[str]:
    with pytest.raises(ConfigError) as info:
        load_campaign(campaign(tmp_path, dispersions, runs=4))
    return info.value.problems


def test_each_dispersion_problem_reads_as_written(tmp_path: Path) -> None:
    # the exact text a user sees for each class of mistake
    units = "m|km|ft"
    assert problems_of(tmp_path, 'lift_to_drag = { distribution = "normal", mean = 0.0, '
                                 "std = 0.1, low = 1 }") == [
        "[dispersions] lift_to_drag: unknown key 'low' for a normal distribution; "
        "allowed: mean, std"]
    assert problems_of(tmp_path, 'lift_to_drag = { distribution = "choice", values = [0.1], '
                                 "weight = [1] }") == [
        "[dispersions] lift_to_drag: unknown key 'weight' for a choice distribution; "
        "allowed: values, weights"]
    assert problems_of(tmp_path, 'lift_to_drag = { distribution = "truncated_normal", '
                                 "mean = 0.0 }") == [
        "[dispersions] lift_to_drag: a truncated_normal distribution needs high, low, std"]
    assert problems_of(tmp_path, 'lift_to_drag = { distribution = "beta" }') == [
        "[dispersions] lift_to_drag: distribution = 'beta'; allowed: fixed, uniform, "
        "normal, truncated_normal, choice"]
    assert problems_of(tmp_path, '"fsw.nope" = 1') == [
        "[dispersions] fsw.nope: unknown flight-software parameter 'nope' (see `chute fsw "
        "params`)"]
    (unknown,) = problems_of(tmp_path, "entry_altitude = 1")
    assert unknown.startswith("[dispersions] entry_altitude: unknown quantity or "
                              "missing/wrong unit suffix; known: entry_flight_path_angle_"
                              "<deg|rad>, entry_velocity_<mps|fps>, entry_altitude_<m|km|ft>,")
    assert ", lift_to_drag, atmosphere, density_scale, " in unknown
    assert unknown.endswith(", aoa_frequency_<hz>, fsw.<parameter>")
    assert problems_of(tmp_path, 'atmosphere = { distribution = "choice", values = "G" }') == [
        "[dispersions] atmosphere: values must be a non-empty list"]
    assert problems_of(tmp_path, 'lift_to_drag = { distribution = "choice", values = [] }') == [
        "[dispersions] lift_to_drag: values must be a non-empty list"]
    assert problems_of(tmp_path, 'lift_to_drag = { distribution = "choice", '
                                 'values = [0.1, "x"] }') == [
        "[dispersions] lift_to_drag: values must be finite numbers"]
    for weights in ("[1]", "[1, -1]", "[0, 0]", '[1, "a"]', '"even"'):
        assert problems_of(tmp_path, 'lift_to_drag = { distribution = "choice", '
                                     f"values = [0.1, 0.2], weights = {weights} }}") == [
            "[dispersions] lift_to_drag: weights must be 2 non-negative numbers with a "
            "positive sum"], weights
    assert problems_of(tmp_path, 'atmosphere = { distribution = "uniform", low = 0, '
                                 "high = 1 }") == [
        "[dispersions] atmosphere: a text quantity takes a fixed or choice distribution"]
    gp = "[dispersions] density_perturbation"
    assert problems_of(tmp_path, 'density_perturbation = { distribution = "gaussian_process", '
                                 "sigma_table_km = [[0, 0.05], [340, 0.1]], "
                                 "correlation_length_km = 1, correlation_length_m = 9, "
                                 "reference_altitude_km = 1, reference_altitude_ft = 9, "
                                 "size = 3 }") == [
        f"{gp}: unknown key 'size'; allowed: distribution, sigma_table_<{units}>, "
        f"correlation_length_<{units}>, reference_altitude_<{units}>",
        f"{gp}: correlation_length is given twice (correlation_length_km, "
        "correlation_length_m)",
        f"{gp}: reference_altitude is given twice (reference_altitude_km, "
        "reference_altitude_ft)"]
    assert problems_of(tmp_path, 'density_perturbation = { distribution = "gaussian_process", '
                                 "sigma_table_km = [[0, 0.05, 1], [340, 0.1]], "
                                 'correlation_length_km = "ten" }') == [
        f"{gp}: sigma_table must be at least two [altitude, sigma] rows of finite numbers",
        f"{gp}: correlation_length = 'ten' must be a finite number > 0"]
    assert problems_of(tmp_path, 'density_perturbation = { distribution = "gaussian_process", '
                                 "sigma_table_km = [[0, 0.05], [340, 0.51]], "
                                 "correlation_length_km = 1 }") == [
        f"{gp}: sigma values [0.51] are outside [0, 0.5] (the standard deviation of the "
        "density factor, a fraction of the mean; above 0.5 it is another reference "
        "atmosphere, not a perturbation of this one)"]


def test_perturbation_tables_at_their_limits(tmp_path: Path) -> None:
    def gp(rows: str, length_m: float) -> str:
        return ('density_perturbation = { distribution = "lognormal_process", '
                f"sigma_table_m = {rows}, correlation_length_m = {length_m!r}, "
                "reference_altitude_m = 40000 }")

    rows = "[[240000, 0.0], [290000, 0.5], [340000, 0.1]]"  # sigma 0 and 0.5 allowed
    # the grid: span / L * 64 nodes, at most 10^6: L = 6.4 m over 100 km is exactly that
    spec = load_campaign(campaign(tmp_path, gp(rows, 6.4), runs=4))
    d = spec.dispersions[0]
    assert (d.key, d.quantity, d.distribution) == ("density_perturbation",) * 2 + (
        "lognormal_process",)
    assert isinstance(d.stream, int) and d.stream == d.params["model"].stream
    assert d.params["model"].altitudes_m == (240000.0, 290000.0, 340000.0)
    over = 6.4 * (1.0 - 5e-7)
    assert problems_of(tmp_path, gp(rows, over)) == [
        f"[dispersions] density_perturbation: correlation_length = {over!r} is too short for "
        "the table's span (more than 10^6 grid nodes)"]
    # an altitude of a row below the sigma of the next is still increasing order
    load_campaign(campaign(tmp_path, gp("[[0.05, 0.01], [400000, 0.2]]", 1000.0), runs=4))
    assert "strictly increasing" in problems_of(
        tmp_path, gp("[[0, 0.01], [0, 0.2], [400000, 0.1]]", 1000.0))[0]


def load_lines(tmp_path: Path, lines: list[str], runs: int):
    """A campaign of these [dispersions] lines, and its dispersions by key."""
    spec = load_campaign(campaign(tmp_path, "\n".join(lines), runs=runs))
    return spec, {d.key: d for d in spec.dispersions}


def test_fsw_and_dimensionless_dispersions_are_taken_as_given(tmp_path: Path) -> None:
    spec, by = load_lines(tmp_path, [
        '"fsw.deploy_ratio" = { distribution = "uniform", low = 0.1, high = 0.2 }',
        '"fsw.deploy_vote_m" = { distribution = "choice", values = [2, 3] }',
        '"fsw.filter_kind" = "boxcar"',
        'lift_to_drag = { distribution = "normal", mean = 0.1, std = 0.01 }',
        'atmosphere = { distribution = "choice", values = ["G", "J"] }',
    ], runs=200)
    assert by["fsw.deploy_ratio"].params == {"low": 0.1, "high": 0.2}
    assert by["fsw.deploy_ratio"].column == "fsw_deploy_ratio"
    assert by["fsw.deploy_vote_m"].params == {"values": [2, 3], "weights": [0.5, 0.5]}
    assert by["fsw.filter_kind"].params == {"value": "boxcar"}
    assert by["lift_to_drag"].params == {"mean": 0.1, "std": 0.01}
    assert by["atmosphere"].params == {"values": ["G", "J"], "weights": [0.5, 0.5]}
    rows = [run_inputs(spec, r) for r in range(200)]
    assert {r["fsw_deploy_vote_m"] for r in rows} == {2, 3}
    assert all(isinstance(r["fsw_deploy_vote_m"], int) for r in rows)
    assert {r["fsw_filter_kind"] for r in rows} == {"boxcar"}
    assert {r["atmosphere"] for r in rows} == {"G", "J"}


def test_support_values_span_each_distribution(tmp_path: Path) -> None:
    from scipy.special import ndtri

    from sim.campaign.spec import SUPPORT_PROBES, support_values

    _, by = load_lines(tmp_path, [
        "entry_altitude_m = 300000.0",
        'atmosphere = { distribution = "choice", values = ["G", "J"] }',
        'lift_to_drag = { distribution = "uniform", low = -0.1, high = 0.3 }',
        'density_scale = { distribution = "normal", mean = 1.0, std = 0.05 }',
        'entry_velocity_mps = { distribution = "truncated_normal", mean = 7600.0, std = 20.0, '
        "low = 7550.0, high = 7700.0 }",
    ], runs=4)
    assert support_values(by["entry_altitude_m"]) == [300000.0]
    assert support_values(by["atmosphere"]) == ["G", "J"]
    assert support_values(by["lift_to_drag"]) == [-0.1, 0.3, *(-0.1 + u * 0.4
                                                              for u in SUPPORT_PROBES)]
    assert support_values(by["density_scale"]) == [1.0 + 0.05 * float(ndtri(u))
                                                   for u in SUPPORT_PROBES]
    tn = support_values(by["entry_velocity_mps"])
    assert tn[:2] == [7550.0, 7700.0] and all(7550.0 <= v <= 7700.0 for v in tn)
    assert tn[2:] == [truncated_normal_ppf(u, 7600.0, 20.0, 7550.0, 7700.0)
                      for u in SUPPORT_PROBES]


def test_choice_weights_and_bounds_at_their_edges(tmp_path: Path) -> None:
    spec = load_campaign(campaign(tmp_path, "\n".join([
        'lift_to_drag = { distribution = "choice", values = [0.1, 0.2, 0.3] }',
        'density_scale = { distribution = "choice", values = [0.9, 1.1], weights = [1, 0] }',
        'entry_velocity_mps = { distribution = "choice", values = [7000, 7100], '
        "weights = [0.5, 0.5] }",
    ]), runs=1200))
    rows = [run_inputs(spec, r) for r in range(1200)]
    for v in (0.1, 0.2, 0.3):  # equal weights by default, over three values
        share = sum(r["lift_to_drag"] == v for r in rows) / 1200
        assert share == pytest.approx(1 / 3, abs=0.055), v  # 4 sigma at 1200 draws
    assert {r["density_scale"] for r in rows} == {0.9}  # a zero weight is allowed, never drawn
    assert {r["entry_velocity_mps"] for r in rows} == {7000, 7100}
    for dist in ("uniform", "truncated_normal"):
        extra = ", mean = 1.0, std = 0.1" if dist == "truncated_normal" else ""
        assert problems_of(tmp_path, f'density_scale = {{ distribution = "{dist}", low = 1.0, '
                                     f"high = 1.0{extra} }}") == [
            "[dispersions] density_scale: needs low < high"], dist
    assert problems_of(tmp_path, 'density_scale = { distribution = "truncated_normal", '
                                 "mean = 1.0, std = 0.0, low = 0.5, high = 1.5 }") == [
        "[dispersions] density_scale: std must be > 0"]
    assert problems_of(tmp_path, 'density_scale = { distribution = "normal", mean = "one", '
                                 "std = 0.1 }") == [
        "[dispersions] density_scale: mean = 'one' is not a finite number"]
    (atm,) = problems_of(tmp_path, 'atmosphere = { distribution = "choice", values = ["Q"] }')
    assert atm.startswith("[dispersions] atmosphere: unknown atmospheres ['Q']; known: G, "
                          "G-exp, H, ")


def test_a_dispersion_parameter_is_set_from_the_command_line(tmp_path: Path) -> None:
    """``--set dispersions.KEY.PARAM=V`` is read as the file's own value (and checked as
    it is); an unknown dispersion, a fixed one, and a one-scenario command are refused,
    each named."""
    from sim.closedloop.scenario import load_scenario, parse_settings

    path = campaign(tmp_path, 'entry_velocity_mps = { distribution = "normal", mean = 7620.0, '
                              "std = 15.0 }\nlift_to_drag = 0.0")
    spec = load_campaign(path, overrides=parse_settings(
        ["dispersions.entry_velocity_mps.std=40.0"]))
    (d, _) = spec.dispersions
    assert d.params["std"] == 40.0
    assert spec.document["overrides"] == ["dispersions.entry_velocity_mps.std=40.0"]
    assert spec.document["campaign"]["dispersions"]["entry_velocity_mps"]["std"] == 40.0
    with pytest.raises(ConfigError) as info:
        load_campaign(path, overrides=parse_settings([
            "dispersions.nope.std=1", "dispersions.lift_to_drag.std=1",
            "dispersions.entry_velocity_mps.stdd=1"]))
    text = "\n".join(info.value.problems)
    assert "the campaign disperses no 'nope'" in text
    assert "lift_to_drag is a fixed value" in text
    assert "unknown key 'stdd'" in text
    with pytest.raises(ConfigError, match="a campaign's dispersion; this command flies one"):
        load_scenario("nominal", overrides=parse_settings(["dispersions.x.std=1"]))
    with pytest.raises(ConfigError, match=r"unknown key path 'dispersions\.x'"):
        parse_settings(["dispersions.x=1"])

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
    for part in ("sigma_table is given twice (sigma_table_km, sigma_table_m)",
                 "unknown key 'shape'", "correlation_length = 0.0 must be a finite number > 0",
                 "reference_altitude = 'high' is not a finite number"):
        assert part in text, part
    for body, part in (
            ("sigma_table_km = [[0, 0.05]], correlation_length_km = 1",
             "at least two [altitude, sigma] rows"),
            ("sigma_table_km = [[0, 0.05], [10, 0.3], [5, 0.1]], correlation_length_km = 1",
             "strictly increasing"),
            ("sigma_table_km = [[0, 0.05], [10, 0.3]], correlation_length_km = 1",
             "sigma values [0.3] are outside [0, 0.25]"),
            ("sigma_table_km = [[0, 0.05], [340, 0.1]]", "needs correlation_length_<m|km|ft>"),
            ("correlation_length_km = 1", "needs sigma_table_<m|km|ft>"),
            ("sigma_table_km = [[0, 0.05], [340, 0.1]], correlation_length_m = 0.001",
             "too short for the table's span")):
        with pytest.raises(ConfigError) as info:
            load_campaign(campaign(tmp_path, 'density_perturbation = { distribution = '
                                             f'"gaussian_process", {body} }}'))
        assert any(part in p for p in info.value.problems), (part, info.value.problems)
    with pytest.raises(ConfigError, match='needs a table with distribution = "gaussian_process"'):
        load_campaign(campaign(tmp_path, 'density_perturbation = { distribution = "normal" }'))

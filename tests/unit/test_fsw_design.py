"""The deploy-ratio design helper (Eq 7, ground side): its domain ends, its inverse to
the last bit, and every refused input named."""

from __future__ import annotations

import math

import pytest

from flightsw.design import deceleration_ratio, design_deploy_ratio, post_peak_velocity_ratio


def test_eq7_is_defined_on_zero_exclusive_to_one_inclusive() -> None:
    assert deceleration_ratio(1.0) == 0.0  # at entry: no deceleration yet
    assert deceleration_ratio(math.exp(-0.5)) == pytest.approx(1.0, rel=1e-15)  # the peak
    for x in (0.0, -0.1, math.nextafter(1.0, 2.0), 1.5, math.nan):
        with pytest.raises(ValueError, match=r"velocity ratio .* must lie in \(0, 1\]"):
            deceleration_ratio(x)


def test_the_post_peak_root_covers_zero_exclusive_to_one_inclusive() -> None:
    # at the peak Eq 7 is flat (a double root): rounding of 1e-16 in the ratio moves the
    # root by about sqrt(1e-16) relative
    assert post_peak_velocity_ratio(1.0) == pytest.approx(math.exp(-0.5), rel=1e-7)
    for r in (0.0, math.nextafter(1.0, 2.0), 1.5, math.nan):
        with pytest.raises(ValueError, match=r"deceleration ratio .* must lie in \(0, 1\]"):
            post_peak_velocity_ratio(r)


@pytest.mark.parametrize("ratio", [1e-300, 1e-9, 0.05, 0.12, 0.5, 0.999])
def test_the_post_peak_root_is_exact_to_the_last_bits(ratio: float) -> None:
    x = post_peak_velocity_ratio(ratio)
    assert 0.0 < x < math.exp(-0.5)
    # Eq 7 evaluated at the root returns the ratio to rounding (a few ulps of Eq 7)
    assert deceleration_ratio(x) == pytest.approx(ratio, rel=1e-15)
    # and it is the post-peak root: Eq 7 rises with x there
    assert deceleration_ratio(x * (1 + 1e-9)) > deceleration_ratio(x)


def test_the_design_returns_what_it_promises() -> None:
    d = design_deploy_ratio(450.0, 5000.0, entry_velocity_uncertainty=0.02, aoa_bias=0.02)
    x = 450.0 / (1.02 * 5000.0)
    assert d.velocity_ratio_design == pytest.approx(x, rel=1e-15)
    assert d.deploy_ratio == deceleration_ratio(x) and d.aoa_bias == 0.02
    assert d.threshold_factor == d.deploy_ratio * 0.98
    assert d.deploy_velocity_max_mps == pytest.approx(450.0, rel=1e-12)
    xn = post_peak_velocity_ratio(d.threshold_factor)
    assert d.velocity_ratio_unbiased_reading == xn
    assert d.deploy_velocity_nominal_mps == xn * 5000.0
    assert d.deploy_velocity_min_mps == pytest.approx(xn * 0.98 * 5000.0, rel=1e-15)


def test_every_bad_design_input_is_named_at_once() -> None:
    with pytest.raises(ValueError) as info:
        design_deploy_ratio(0.0, math.nan, entry_velocity_uncertainty=0.5, aoa_bias=0.5)
    text = str(info.value)
    assert text.count(" must ") == 4 and text.startswith("max_deploy_velocity = 0.0")
    assert "must be finite and > 0; entry_velocity = nan" in text  # joined by "; "
    for part in ("max_deploy_velocity = 0.0 m/s must be finite and > 0",
                 "entry_velocity = nan m/s must be finite and > 0",
                 "entry_velocity_uncertainty = 0.5 must lie in [0, 0.5)",
                 "aoa_bias = 0.5 must lie in [0, 0.5)"):
        assert part in text
    assert text.endswith("(a margin for a low reading; a body that reads high needs none "
                         "here)")
    for bad, message in (
            ({"max_deploy_velocity_mps": math.inf}, "max_deploy_velocity = inf m/s must be"),
            ({"entry_velocity_mps": -1.0}, "entry_velocity = -1.0 m/s must be finite and > 0"),
            ({"entry_velocity_mps": 0.0}, "entry_velocity = 0.0 m/s must be finite and > 0"),
            ({"entry_velocity_mps": math.inf}, "entry_velocity = inf m/s must be"),
            ({"entry_velocity_uncertainty": 1.0}, "entry_velocity_uncertainty = 1.0 must"),
            ({"aoa_bias": 1.0}, "aoa_bias = 1.0 must"),
            ({"entry_velocity_uncertainty": -0.01}, "entry_velocity_uncertainty = -0.01 must"),
            ({"aoa_bias": -0.01}, "aoa_bias = -0.01 must")):
        args = {"max_deploy_velocity_mps": 450.0, "entry_velocity_mps": 5000.0, **bad}
        with pytest.raises(ValueError) as info:
            design_deploy_ratio(**args)  # type: ignore[arg-type]
        assert str(info.value).startswith(message), (bad, str(info.value))
    # small but positive velocities are fine
    assert design_deploy_ratio(0.5, 1.0).velocity_ratio_design == 0.5


def test_a_design_velocity_at_the_peak_has_no_post_peak_root() -> None:
    with pytest.raises(ValueError, match=r"at or above the peak's e\^\(-1/2\)"):
        design_deploy_ratio(math.exp(-0.5), 1.0)
    design_deploy_ratio(math.nextafter(math.exp(-0.5), 0.0), 1.0)

"""Deploy-ratio design helper (second note, Eq 7; stdlib only, ground-side).

Eq 7 (Allen-Eggers, exponential atmosphere, no gravity) relates the
deceleration ratio to the velocity ratio x = V/V_E::

    a / a_max = e x^2 ln(1 / x^2)                                   (Eq 7)

It has two roots for every ratio below 1; after the peak x < e^(-1/2) and
a/a_max rises monotonically with x, so a larger ratio fires earlier, faster.

Design, for a largest acceptable deploy velocity V_max:

1. Entry-velocity uncertainty u: the deploy velocity is x V_E, so the highest
   V_E = (1 + u) V_E,nom must still give x V_E <= V_max:
   x_design = V_max / ((1 + u) V_E,nom).
2. Eq 7 gives the ratio r = e x^2 ln(1/x^2) at x_design.
3. Angle-of-attack bias b: a body-mounted accelerometer oscillating about the
   drag vector reads low (the note: about 2% at 20 deg). If the sample at
   deploy reads b low while the peak read true, the trigger fires at the true
   ratio r_set / (1 - b); setting r_set = r (1 - b) keeps the true ratio at or
   below r. The flight software takes ``deploy_ratio = r`` and
   ``aoa_bias = b`` and compares against r (1 - b) peak.
"""

from __future__ import annotations

import math
from typing import NamedTuple

_X_PEAK = math.exp(-0.5)


def deceleration_ratio(velocity_ratio: float) -> float:
    """a/a_max at V/V_E (Eq 7)."""
    x = velocity_ratio
    if not 0.0 < x <= 1.0:
        raise ValueError(f"velocity ratio {x!r} must lie in (0, 1]")
    return math.e * x * x * math.log(1.0 / (x * x))


def post_peak_velocity_ratio(ratio: float) -> float:
    """The post-peak root of Eq 7: V/V_E at a/a_max = ``ratio`` after the peak.

    Bisection on (0, e^(-1/2)], where Eq 7 is monotonic, until the bracket is two
    adjacent doubles (at most about 1,080 halvings from (0, e^(-1/2)], in practice ~55);
    the result is their midpoint, rounded.
    """
    if not 0.0 < ratio <= 1.0:
        raise ValueError(f"deceleration ratio {ratio!r} must lie in (0, 1]")
    lo, hi = 0.0, _X_PEAK
    while True:
        mid = 0.5 * (lo + hi)
        # a relative tolerance cannot stop it: one ulp is 1.1e-16 to 2.2e-16 relative
        if not lo < mid < hi:
            return mid
        if deceleration_ratio(mid) < ratio:
            lo = mid
        else:
            hi = mid


class DeployRatioDesign(NamedTuple):
    """Result of :func:`design_deploy_ratio` (velocities in m/s)."""

    deploy_ratio: float
    aoa_bias: float
    threshold_factor: float
    velocity_ratio_design: float
    velocity_ratio_unbiased_reading: float
    deploy_velocity_max_mps: float
    deploy_velocity_nominal_mps: float
    deploy_velocity_min_mps: float


def design_deploy_ratio(max_deploy_velocity_mps: float, entry_velocity_mps: float,
                        entry_velocity_uncertainty: float = 0.0,
                        aoa_bias: float = 0.0) -> DeployRatioDesign:
    """Choose ``deploy_ratio`` from a largest acceptable deploy velocity.

    Parameters
    ----------
    max_deploy_velocity_mps : float
        Largest acceptable deploy velocity (heating, q, Mach limit), m/s.
    entry_velocity_mps : float
        Nominal entry velocity V_E, m/s.
    entry_velocity_uncertainty : float
        Fractional uncertainty u of V_E (0.02 = +-2%).
    aoa_bias : float
        Largest fractional low reading at deploy from angle-of-attack
        oscillation (the note: 0.02 at 20 deg). A margin, so never negative:
        a body that reads high deploys later (slower), inside the bound
        already; the flight parameter ``aoa_bias`` may be negative to correct
        a known high reading, but then the bound holds only if the reading is
        as high as assumed.

    Returns
    -------
    DeployRatioDesign
        ``deploy_ratio`` r (Eq 7 at the design velocity ratio), ``aoa_bias`` b,
        the threshold factor r (1 - b); the deploy velocity at the highest V_E
        with the worst low reading (= the design maximum), at the nominal V_E
        with a true reading (fires at r (1 - b)), and at the lowest V_E with a
        true reading.

    Raises
    ------
    ValueError
        Non-positive velocities, a design velocity ratio at or above the peak's
        e^(-1/2) (no post-peak root), u outside [0, 0.5) or b outside [0, 0.5).
    """
    v_max, v_e, u, b = (max_deploy_velocity_mps, entry_velocity_mps,
                        entry_velocity_uncertainty, aoa_bias)
    problems = []
    if not (math.isfinite(v_max) and v_max > 0.0):
        problems.append(f"max_deploy_velocity = {v_max!r} m/s must be finite and > 0")
    if not (math.isfinite(v_e) and v_e > 0.0):
        problems.append(f"entry_velocity = {v_e!r} m/s must be finite and > 0")
    if not (0.0 <= u < 0.5):
        problems.append(f"entry_velocity_uncertainty = {u!r} must lie in [0, 0.5)")
    if not (0.0 <= b < 0.5):
        problems.append(f"aoa_bias = {b!r} must lie in [0, 0.5) (a margin for a low reading; "
                        "a body that reads high needs none here)")
    if problems:
        raise ValueError("; ".join(problems))
    x = v_max / ((1.0 + u) * v_e)
    if not x < _X_PEAK:
        raise ValueError(
            f"design velocity ratio V_max / ((1 + u) V_E) = {x:.6g} is at or above the peak's "
            f"e^(-1/2) = {_X_PEAK:.6f}: no post-peak root of Eq 7")
    r = deceleration_ratio(x)
    factor = r * (1.0 - b)
    x_nominal = post_peak_velocity_ratio(factor)
    return DeployRatioDesign(
        deploy_ratio=r, aoa_bias=b, threshold_factor=factor, velocity_ratio_design=x,
        velocity_ratio_unbiased_reading=x_nominal,
        deploy_velocity_max_mps=x * (1.0 + u) * v_e,
        deploy_velocity_nominal_mps=x_nominal * v_e,
        deploy_velocity_min_mps=x_nominal * (1.0 - u) * v_e,
    )

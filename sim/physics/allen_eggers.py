"""Allen-Eggers closed forms for ballistic entry (second note, Eqs 1-3, 5-7).

Assumptions of the closed forms: constant C_D, gravity negligible against drag,
flat planet, exponential atmosphere rho = rho0 exp(-beta h) (Eq 2), constant
flight-path angle theta_E. The note prints Eqs 1 and 3 with theta positive
downward; here angles are negative downward (-90 deg = vertical), so
|sin theta_E| is used throughout (docs/reference.md section 3).

Symbols: V_E entry speed, m/(C_D A) ballistic parameter, beta inverse scale
height, Delta y altitude above the peak-deceleration altitude.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from scipy.special import lambertw


def _sin_abs(entry_angle_rad: float) -> float:
    s = abs(math.sin(entry_angle_rad))
    if s == 0.0:
        raise ValueError("the Allen-Eggers forms need a non-zero entry angle")
    return s


def velocity_at_altitude(
    altitude_m: float,
    entry_velocity_mps: float,
    rho0_kg_m3: float,
    beta_per_m: float,
    m_over_cda_kg_m2: float,
    entry_angle_rad: float,
) -> float:
    """Eq 1: V = V_E exp[-(C_D A rho0 / (2 beta m |sin theta_E|)) e^(-beta h)], m/s.

    Parameters
    ----------
    altitude_m : float
        h, m.
    entry_velocity_mps : float
        V_E, m/s.
    rho0_kg_m3 : float
        rho0 of Eq 2, kg/m^3.
    beta_per_m : float
        beta of Eq 2, 1/m.
    m_over_cda_kg_m2 : float
        m/(C_D A), kg/m^2.
    entry_angle_rad : float
        theta_E, rad.
    """
    k = rho0_kg_m3 / (2.0 * beta_per_m * m_over_cda_kg_m2 * _sin_abs(entry_angle_rad))
    return entry_velocity_mps * math.exp(-k * math.exp(-beta_per_m * altitude_m))


def density_from_velocity(
    velocity_mps: float,
    entry_velocity_mps: float,
    beta_per_m: float,
    m_over_cda_kg_m2: float,
    entry_angle_rad: float,
) -> float:
    """Eq 3: rho = -2 beta (m/C_D A) |sin theta_E| ln(V/V_E), kg/m^3."""
    return (
        -2.0
        * beta_per_m
        * m_over_cda_kg_m2
        * _sin_abs(entry_angle_rad)
        * math.log(velocity_mps / entry_velocity_mps)
    )


def velocity_ratio_from_peak_offset(beta_delta_y: float) -> float:
    """Eq 5: V/V_E = exp(-e^(-beta Delta y) / 2) at beta Delta y above the peak."""
    return math.exp(-0.5 * math.exp(-beta_delta_y))


def deceleration_ratio_from_peak_offset(beta_delta_y: float) -> float:
    """Eq 6: a/a_max = e^(-beta Delta y) exp(1 - e^(-beta Delta y))."""
    x = math.exp(-beta_delta_y)
    return x * math.exp(1.0 - x)


def deceleration_ratio(velocity_ratio: float) -> float:
    """Eq 7: a_dep/a_max = -2e (V/V_E)^2 ln(V/V_E).

    Parameters
    ----------
    velocity_ratio : float
        V/V_E in (0, 1].
    """
    if not (0.0 < velocity_ratio <= 1.0):
        raise ValueError(f"velocity ratio {velocity_ratio!r} must be in (0, 1]")
    return -2.0 * math.e * velocity_ratio**2 * math.log(velocity_ratio)


class Eq7Roots(NamedTuple):
    """Both velocity ratios V/V_E at which a/a_max equals a given ratio."""

    post_peak: float
    pre_peak: float


def velocity_ratios(deceleration_ratio_value: float) -> Eq7Roots:
    """Eq 7 inverted: both roots of -2e u^2 ln u = r.

    With y = u^2 the equation is y ln y = -r/e, so ln y = W(-r/e): the
    principal branch W0 gives the pre-peak root (u > e^-1/2), the lower
    branch W-1 the post-peak root a trigger must fire on (docs/reference.md
    section 3).

    Parameters
    ----------
    deceleration_ratio_value : float
        r = a/a_max in (0, 1].

    Returns
    -------
    Eq7Roots
        (post_peak, pre_peak); both e^-1/2 at r = 1.
    """
    r = deceleration_ratio_value
    if not (math.isfinite(r) and 0.0 < r <= 1.0):
        raise ValueError(f"deceleration ratio {r!r} must be in (0, 1]")
    c = -r / math.e
    if r == 1.0:
        peak = math.exp(-0.5)
        return Eq7Roots(peak, peak)
    post = math.exp(0.5 * lambertw(c, -1).real)
    pre = math.exp(0.5 * lambertw(c, 0).real)
    return Eq7Roots(post, pre)


class PeakDeceleration(NamedTuple):
    """Peak deceleration of the closed form."""

    deceleration_mps2: float
    altitude_m: float
    velocity_mps: float
    density_kg_m3: float


def peak_deceleration(
    entry_velocity_mps: float,
    rho0_kg_m3: float,
    beta_per_m: float,
    m_over_cda_kg_m2: float,
    entry_angle_rad: float,
) -> PeakDeceleration:
    """Peak deceleration, its altitude, speed and density (Allen-Eggers).

    a_max = beta V_E^2 |sin theta_E| / (2e), at V* = V_E e^(-1/2), where
    rho* = beta (m/C_D A) |sin theta_E|, so h* = ln(rho0 / rho*) / beta.

    Parameters
    ----------
    entry_velocity_mps, rho0_kg_m3, beta_per_m, m_over_cda_kg_m2, entry_angle_rad : float
        As in :func:`velocity_at_altitude`.
    """
    s = _sin_abs(entry_angle_rad)
    rho_star = beta_per_m * m_over_cda_kg_m2 * s
    return PeakDeceleration(
        beta_per_m * entry_velocity_mps**2 * s / (2.0 * math.e),
        math.log(rho0_kg_m3 / rho_star) / beta_per_m,
        entry_velocity_mps * math.exp(-0.5),
        rho_star,
    )

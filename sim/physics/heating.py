"""Parachute heating constraint of the second note (Eq 4) and Fig 2.

Leading-edge laminar heating scales as q_dot ~ rho^0.5 V^n with n = 3.0 to 3.5
(Eq 4). It is scaled from the Hyperflo parachute's demonstrated deployment at
Mach 4 and 120,000 ft in the US Standard Atmosphere 1962 (rho = 1.290e-5
slug/ft^3, a = 1020.8 ft/s, so V = 4083 ft/s; docs/reference.md section 1). The
heating ratio is q_dot / q_dot(Hyperflo); a deployment is acceptable for heating
where it is at most 1.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from scipy.optimize import brentq

from sim.physics.allen_eggers import density_from_velocity
from sim.units import ft_to_m

#: Hyperflo demonstration point (Cook Electric Company; second note, ref 3).
HYPERFLO_MACH = 4.0
HYPERFLO_ALTITUDE_M = ft_to_m(120_000.0)
#: Range of the heating exponent n in Eq 4.
HEATING_EXPONENTS = (3.0, 3.5)


class HeatingReference(NamedTuple):
    """The point heating is scaled from."""

    density_kg_m3: float
    velocity_mps: float


def hyperflo_reference() -> HeatingReference:
    """The Hyperflo point from the project's US 1962 atmosphere (computed, not typed in)."""
    from sim.physics.atmosphere import (
        load_atmosphere,  # deferred: only callers that need it load configs
    )

    us62 = load_atmosphere("us1962")
    rho, _, _, sound = us62.state(HYPERFLO_ALTITUDE_M)
    return HeatingReference(rho, HYPERFLO_MACH * sound)


def heating_ratio(
    density_kg_m3: float, velocity_mps: float, exponent_n: float, reference: HeatingReference
) -> float:
    """q_dot / q_dot_ref = (rho/rho_ref)^0.5 (V/V_ref)^n (Eq 4).

    Parameters
    ----------
    density_kg_m3 : float
        Free-stream density, kg/m^3.
    velocity_mps : float
        Speed, m/s.
    exponent_n : float
        Velocity exponent n of Eq 4 (3.0 to 3.5).
    reference : HeatingReference
        Scaling point.
    """
    return math.sqrt(density_kg_m3 / reference.density_kg_m3) * (
        velocity_mps / reference.velocity_mps
    ) ** exponent_n


def equal_heating_density(
    velocity_mps: float, exponent_n: float, reference: HeatingReference
) -> float:
    """Density on the line of equal heating (Eq 4 = reference), kg/m^3.

    rho = rho_ref (V_ref / V)^(2n).
    """
    return reference.density_kg_m3 * (reference.velocity_mps / velocity_mps) ** (2.0 * exponent_n)


def max_deployment_velocity(
    beta_per_m: float,
    m_over_cda_kg_m2: float,
    entry_velocity_mps: float,
    entry_angle_rad: float,
    exponent_n: float,
    reference: HeatingReference,
) -> float:
    """Largest deployment speed that keeps heating at or below the reference (Fig 2).

    Along the Allen-Eggers density-velocity path (Eq 3) the heating ratio
    rises from zero at entry, peaks, and falls back to zero as V -> 0. The
    allowed deployment velocity is its low-speed crossing of 1: below it every
    point of the path heats less than the Hyperflo point.

    Parameters
    ----------
    beta_per_m : float
        Inverse scale height, 1/m.
    m_over_cda_kg_m2 : float
        m/(C_D A), kg/m^2.
    entry_velocity_mps : float
        V_E, m/s.
    entry_angle_rad : float
        theta_E, rad (sign ignored, docs/reference.md section 3).
    exponent_n : float
        n of Eq 4.
    reference : HeatingReference
        Scaling point.

    Returns
    -------
    float
        V_dep,max in m/s; ``entry_velocity_mps`` if the path never exceeds the
        reference heating.
    """

    def excess(log_u: float) -> float:
        # log of the heating ratio along the path, as a function of ln(V/V_E)
        u = math.exp(log_u)
        rho = density_from_velocity(u * entry_velocity_mps, entry_velocity_mps, beta_per_m,
                                    m_over_cda_kg_m2, entry_angle_rad)
        return math.log(heating_ratio(rho, u * entry_velocity_mps, exponent_n, reference))

    # the ratio along Eq 3 is ~ (-ln u)^0.5 u^n: its peak is at ln u = -1/(2n)
    log_u_peak = -1.0 / (2.0 * exponent_n)
    if excess(log_u_peak) <= 0.0:
        return entry_velocity_mps
    lo = log_u_peak
    while excess(lo) > 0.0:
        lo *= 2.0
        if lo < -700.0:  # pragma: no cover - would need rho_ref -> 0
            raise ValueError("heating ratio stays above 1 down to V -> 0")
    root = brentq(excess, lo, log_u_peak, xtol=1e-14, rtol=1e-15)
    return entry_velocity_mps * math.exp(root)

"""Oblique shocks: the Rankine-Hugoniot jump for a perfect or an equilibrium gas.

Across the shock (normal components w, mass flux m = rho_1 w_1)::

    rho_2 w_2 = rho_1 w_1
    p_2 = p_1 + m w_1 (1 - 1/r)               r = rho_2 / rho_1
    i_2 = i_1 + w_1^2 / 2 (1 - 1/r^2)

and the gas's equation of state closes it: for the equilibrium gas, T_2 from
(rho_2, p_2) by Eq 1 with Eq 3, then i(rho_2, T_2) must equal i_2. The
residual vanishes at r = 1 (no shock) and at the physical compression; only
the non-trivial root is returned (bracketed on a grid away from 1, then
Brent). :func:`perfect_gas_density_ratio` is the closed form for a perfect gas.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from sim.gas.lighthill import GasModel


class ShockError(ValueError):
    """No compression shock for the given state (e.g. a subsonic normal component)."""


@dataclass(frozen=True)
class GasState:
    """A reduced state: ln rho, T, and the values that follow from them."""

    sigma: float
    t: float
    p: float
    i: float
    alpha: float

    @classmethod
    def of(cls, gas: GasModel, sigma: float, t: float) -> GasState:
        """The state (sigma, T) of ``gas``."""
        return cls(sigma, t, gas.pressure(sigma, t), gas.enthalpy(sigma, t),
                   gas.alpha(sigma, t))


@dataclass(frozen=True)
class ShockJump:
    """The state behind a shock and the normal velocities (reduced)."""

    density_ratio: float
    upstream: GasState
    downstream: GasState
    w1: float
    w2: float


def perfect_gas_density_ratio(gamma: float, normal_mach: float) -> float:
    """rho_2/rho_1 = (gamma + 1) M_n^2 / ((gamma - 1) M_n^2 + 2) (Rankine-Hugoniot)."""
    m2 = normal_mach * normal_mach
    return (gamma + 1.0) * m2 / ((gamma - 1.0) * m2 + 2.0)


def normal_shock(gas: GasModel, upstream: GasState, w1: float,
                 r_max: float = 200.0) -> ShockJump:
    """The jump for upstream state ``upstream`` and normal velocity ``w1`` (reduced).

    Raises
    ------
    ShockError
        The normal component is not supersonic (frozen sound speed), or no
        compression root exists below ``r_max``.
    """
    c2 = gas.frozen_sound_speed_sq(upstream.sigma, upstream.t)
    if not w1 * w1 > c2:
        raise ShockError(f"normal Mach number {w1 / math.sqrt(c2):.6g} is not supersonic")
    rho1 = math.exp(upstream.sigma)
    m = rho1 * w1

    def residual(r: float) -> float:
        sigma2 = upstream.sigma + math.log(r)
        p2 = upstream.p + m * w1 * (1.0 - 1.0 / r)
        i2 = upstream.i + 0.5 * w1 * w1 * (1.0 - 1.0 / (r * r))
        t2 = gas.temperature_from_pressure(sigma2, p2)
        return (gas.enthalpy(sigma2, t2) - i2) / i2

    grid = np.geomspace(1.0 + 1e-4, r_max, 80)
    values = [residual(float(r)) for r in grid]
    lo = hi = None
    # the last sign change: the first grid points sit beside the trivial root r = 1
    for j in range(len(grid) - 1, 0, -1):
        if values[j - 1] == 0.0 or values[j - 1] * values[j] < 0.0:
            lo, hi = float(grid[j - 1]), float(grid[j])
            break
    if lo is None or hi is None:
        raise ShockError(f"no compression root for density ratio in (1, {r_max:g}]")
    r = brentq(residual, lo, hi, xtol=1e-14, rtol=1e-15, maxiter=200)
    sigma2 = upstream.sigma + math.log(r)
    p2 = upstream.p + m * w1 * (1.0 - 1.0 / r)
    t2 = gas.temperature_from_pressure(sigma2, p2)
    return ShockJump(r, upstream, GasState.of(gas, sigma2, t2), w1, w1 / r)

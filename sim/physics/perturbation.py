"""Correlated density perturbations: rho(h) = rho_ref(h) (1 + delta(h)), 1 + delta lognormal.

The density factor 1 + delta is lognormal: ln(1 + delta) = s(h) z(h) - s(h)^2 / 2, with z a
unit Gaussian process in altitude of exponential correlation,
Corr[z(h1), z(h2)] = exp(-|h1 - h2| / L), and s^2 = ln(1 + sigma^2). The lognormal's
moments (e.g. Johnson, Kotz and Balakrishnan, *Continuous Univariate Distributions* 1,
2nd ed., 1994, chapter 14) give exactly

    E[1 + delta] = 1,   Std[1 + delta] = sigma(h),

the mean density and the standard deviation the table states, and 1 + delta > 0 for every
draw: a perturbation can never make the density zero or negative, so nothing is refused
or clipped. sigma(h) and L are the two statistics an engineering atmosphere such as
Mars-GRAM gives for its random density perturbations (a standard deviation in percent of
the mean at each height, and a vertical correlation scale); the example missions' tables
are GRAM's ``DensityStandardDeviation_pct`` column (``configs/campaigns``).

The correlation of the factor itself is that of a lognormal pair,

    Corr[1 + delta1, 1 + delta2] = (exp(s1 s2 r) - 1) / (sigma1 sigma2),  r = exp(-dh / L),

equal to r at r = 0 and r = 1 and slightly below it between: by at most 0.0012 at
sigma = 0.1, 0.0076 at sigma = 0.25 and 0.028 at sigma = ``MAX_SIGMA`` = 0.5
(:func:`factor_correlation`).

z is exactly the first-order autoregression on a uniform grid of spacing dh (the
exponential covariance is the one Gaussian process that is Markov: Ornstein-Uhlenbeck
sampled at the nodes; Rasmussen and Williams, *Gaussian Processes for Machine Learning*,
2006, section 4.2.1)::

    z_0 = e_0,   z_k = phi z_(k-1) + sqrt(1 - phi^2) e_k,   phi = exp(-dh / L)
    delta_k = expm1(s_k z_k - s_k^2 / 2)

with e_k independent standard normals. The draws are e_k =
:func:`sim.rng.normal` (seed, run, stream, k): run i's profile is a pure
function of (seed, i, stream) whatever the chunking or the number of workers.
Nodes are ``NODES_PER_LENGTH`` per correlation length; between nodes the
flight's :func:`sim.physics.dynamics.perturbation_at` interpolates delta linearly (which
keeps 1 + delta positive and its mean 1, and lowers its variance mid-way between two nodes
by a factor of about (1 + phi) / 2 = 1 - dh / (2 L), 0.8% at 64 nodes per length).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.rng import normal

#: Grid nodes per correlation length.
NODES_PER_LENGTH = 64
#: Largest sigma(h) accepted. A lognormal factor is positive at any sigma, but above about
#: 0.5 it is no longer a perturbation of the reference atmosphere (its median falls to
#: 1 / sqrt(1 + sigma^2) = 0.89 of the mean, and its correlation departs from exp(-dh/L) by
#: up to 0.028: module docstring): a mission with larger uncertainty flies another reference.
MAX_SIGMA = 0.5


class PerturbationError(ValueError):
    """A drawn profile is not a positive, finite density factor (cannot happen for a
    lognormal draw of finite sigma; kept as the guard that says so if it ever does)."""


def log_sigma(sigma: np.ndarray | float) -> np.ndarray:
    """s = sqrt(ln(1 + sigma^2)): the standard deviation of ln(1 + delta) whose lognormal
    factor has standard deviation sigma (module docstring)."""
    return np.sqrt(np.log1p(np.square(sigma)))


def factor_correlation(sigma1: float, sigma2: float, r: np.ndarray | float) -> np.ndarray:
    """Corr[1 + delta1, 1 + delta2] for the factors' sigmas and z's correlation r
    (module docstring): (exp(s1 s2 r) - 1) / (sigma1 sigma2)."""
    s1, s2 = log_sigma(sigma1), log_sigma(sigma2)
    return np.expm1(s1 * s2 * np.asarray(r)) / (sigma1 * sigma2)


@dataclass(frozen=True)
class DensityPerturbation:
    """The model of one campaign's density perturbations (SI).

    Attributes
    ----------
    altitudes_m : tuple of float
        Rows of the sigma table, strictly increasing, m.
    sigma : tuple of float
        sigma(h) at the rows: the standard deviation of 1 + delta (a fraction of
        rho_ref), each in [0, MAX_SIGMA].
    correlation_length_m : float
        L, m.
    stream : int
        Random stream id of the draws.
    """

    altitudes_m: tuple[float, ...]
    sigma: tuple[float, ...]
    correlation_length_m: float
    stream: int

    def grid(self) -> tuple[float, float, int]:
        """(first node m, spacing m, node count): the table's span at NODES_PER_LENGTH per L."""
        base = self.altitudes_m[0]
        span = self.altitudes_m[-1] - base
        step = self.correlation_length_m / NODES_PER_LENGTH
        n = max(2, math.ceil(span / step) + 1)
        return base, step, n

    def sigma_at(self, altitude_m: np.ndarray | float) -> np.ndarray:
        """sigma(h): linear in the table, end rows held outside."""
        return np.interp(altitude_m, self.altitudes_m, self.sigma)

    def nodes(self, seed: int, run: int, compiled: bool = True) -> np.ndarray:
        """delta at the grid nodes for run ``run``, unchecked (:meth:`profile` checks)."""
        base, step, n = self.grid()
        s = np.ascontiguousarray(log_sigma(self.sigma_at(base + step * np.arange(n))))
        phi = math.exp(-step / self.correlation_length_m)
        draw = _compiled_draw() if compiled else draw_profile
        return draw(int(seed), int(run), int(self.stream), s, phi)

    def value_at(self, delta: np.ndarray, altitude_m: float) -> float:
        """delta(h) of a node profile, linear between nodes (as the flight evaluates it)."""
        base, step, n = self.grid()
        return float(np.interp(altitude_m, base + step * np.arange(n), delta))

    def profile(self, seed: int, run: int, compiled: bool = True) -> np.ndarray:
        """delta at the grid nodes for run ``run`` (see the module docstring).

        ``compiled`` draws with :func:`draw_profile` compiled by numba
        (bit-identical; ~50 us where interpreted Philox takes ~30 ms a profile).

        Raises
        ------
        PerturbationError
            If 1 + delta is not positive and finite at some node (a lognormal draw never
            is; the guard names the node if the arithmetic ever says otherwise).
        """
        delta = self.nodes(seed, run, compiled)
        base, step, _ = self.grid()
        bad = np.flatnonzero(~(np.isfinite(delta) & (1.0 + delta > 0.0)))
        if bad.size:
            k = int(bad[0])
            raise PerturbationError(
                f"density perturbation of run {run}: 1 + delta = {1.0 + delta[k]:.3g} at "
                f"{(base + step * k) / 1000.0:.3f} km (not a positive, finite density)")
        return delta


def draw_profile(seed: int, run: int, stream: int, s_nodes: np.ndarray, phi: float
                 ) -> np.ndarray:
    """delta_k = expm1(s_k z_k - s_k^2 / 2), z the unit AR(1) of coefficient phi (module
    docstring).

    Parameters
    ----------
    seed, run, stream : int
        Counter-RNG key and stream (:func:`sim.rng.normal`, counter k).
    s_nodes : numpy.ndarray
        s at the nodes (:func:`log_sigma` of sigma).
    phi : float
        exp(-dh / L), in [0, 1).
    """
    n = s_nodes.size
    out = np.empty(n)
    innovation = math.sqrt(1.0 - phi * phi)
    z = 0.0
    for k in range(n):
        e = normal(seed, run, stream, k)
        z = e if k == 0 else phi * z + innovation * e
        s = s_nodes[k]
        # expm1: delta itself, accurate for the few-percent sigmas near the ground
        out[k] = math.expm1(s * z - 0.5 * s * s)
    return out


def _compiled_draw() -> Any:
    from sim.jit import compile_function

    return compile_function(draw_profile)

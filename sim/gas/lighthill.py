"""Lighthill's ideal dissociating gas in equilibrium, and a perfect gas behind the same interface.

Third note, Eqs 1-3 and 7-9, in Lighthill's reduced units (symbols as in the
note)::

    T = T / theta_d,  rho = rho / rho_d,  p = p / (rho_d R theta_d),
    i = h / (R theta_d),  velocities in sqrt(R theta_d)

    p = rho T (1 + alpha)                                   Eq 1
    i = (4 + alpha) T + alpha                               Eq 2
    rho alpha^2 / (1 - alpha) = exp(-1/T)                   Eq 3
    dT = T phi drho / (rho psi)             (isentropic)    Eq 8
    c^2 = T [2 / (2 - alpha) + phi^2 / psi] (equilibrium)   Eq 9
    phi = 1 + alpha + alpha (1 - alpha) / ((2 - alpha) T)
    psi = 3 + alpha (1 - alpha) / ((2 - alpha) T^2)

with R = R* / M the gas constant of the undissociated (diatomic) gas. The
frozen sound speed (alpha held) is c_f^2 = (1 + alpha)(4 + alpha) T / 3, so
the undissociated gas has gamma = 4/3. alpha comes from Eq 3 in logarithms:
in a cold free stream it is about 1e-53 and exp(-1/T) alone would underflow
for colder states.

:class:`PerfectGas` gives the same functions for a calorically perfect gas
(reduced by a reference temperature and density), so the shock and cone
solvers take either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from scipy.optimize import brentq

from sim.config import ConfigError, Field, configs_dir, load_toml, parse_table
from sim.units import UNIVERSAL_GAS_CONSTANT_J_KMOLK

#: Above this the model's neglect of ionisation matters (issue 6).
IONISATION_WARNING_K = 7000.0


class GasModel:
    """The reduced-unit functions the shock and cone solvers need.

    Every method takes ``sigma`` = ln(reduced density) and the reduced
    temperature ``t``. Units: ``temperature_unit_k``, ``density_unit_kg_m3``,
    pressure ``density_unit * R * temperature_unit`` Pa, velocity
    ``sqrt(R * temperature_unit)`` m/s.
    """

    name: str
    gas_constant_j_kgk: float
    temperature_unit_k: float
    density_unit_kg_m3: float

    @property
    def pressure_unit_pa(self) -> float:
        """Pa per reduced pressure unit."""
        return self.density_unit_kg_m3 * self.gas_constant_j_kgk * self.temperature_unit_k

    @property
    def velocity_unit_mps(self) -> float:
        """m/s per reduced velocity unit."""
        return math.sqrt(self.gas_constant_j_kgk * self.temperature_unit_k)

    def alpha(self, sigma: float, t: float) -> float:
        """Equilibrium dissociation fraction (0 for a perfect gas)."""
        raise NotImplementedError

    def pressure(self, sigma: float, t: float) -> float:
        """Reduced pressure."""
        raise NotImplementedError

    def enthalpy(self, sigma: float, t: float) -> float:
        """Reduced specific enthalpy."""
        raise NotImplementedError

    def sound_speed_sq(self, sigma: float, t: float) -> float:
        """Equilibrium (dp/drho)_s, reduced."""
        raise NotImplementedError

    def frozen_sound_speed_sq(self, sigma: float, t: float) -> float:
        """(dp/drho)_s at fixed composition, reduced."""
        raise NotImplementedError

    def dlogt_dsigma(self, sigma: float, t: float) -> float:
        """d ln T / d ln rho along an isentrope (Eq 8)."""
        raise NotImplementedError

    def temperature_from_pressure(self, sigma: float, p: float) -> float:
        """The reduced T at which the state (sigma, T) has pressure p."""
        raise NotImplementedError

    def temperature_from_enthalpy(self, sigma: float, i: float) -> float:
        """The reduced T at which the state (sigma, T) has enthalpy i."""
        raise NotImplementedError


def log_alpha(sigma: float, t: float) -> float:
    """ln alpha from Eq 3, alpha^2 / (1 - alpha) = K, ln K = -1/T - ln rho.

    The root of alpha^2 + K alpha - K = 0 in (0, 1) is
    alpha = 2 sqrt(K) / (sqrt(K) + sqrt(K + 4)), taken in logarithms so that a
    cold state (ln K ~ -250) neither underflows nor loses digits.
    """
    log_k = -1.0 / t - sigma
    half = 0.5 * log_k
    if half > 300.0:  # K huge: alpha -> 1 (1 - alpha ~ 1/K)
        return math.log1p(-1.0 / (math.exp(log_k) + 1.0))
    s = math.exp(half)
    return math.log(2.0) + half - math.log(s + math.sqrt(s * s + 4.0))


@dataclass(frozen=True)
class LighthillGas(GasModel):
    """Lighthill's ideal dissociating gas (third note Eqs 1-3, 7-9), equilibrium.

    Parameters
    ----------
    name : str
        ``oxygen``, ``nitrogen``, ...
    dissociation_temperature_k : float
        theta_d, K.
    characteristic_density_kg_m3 : float
        rho_d, kg/m^3.
    molar_mass_kg_kmol : float
        Of the undissociated molecule; R = R* / M.
    """

    name: str
    dissociation_temperature_k: float
    characteristic_density_kg_m3: float
    molar_mass_kg_kmol: float

    @property
    def gas_constant_j_kgk(self) -> float:  # type: ignore[override]
        """R of the undissociated gas, J/(kg K)."""
        return UNIVERSAL_GAS_CONSTANT_J_KMOLK / self.molar_mass_kg_kmol

    @property
    def temperature_unit_k(self) -> float:  # type: ignore[override]
        """theta_d, K."""
        return self.dissociation_temperature_k

    @property
    def density_unit_kg_m3(self) -> float:  # type: ignore[override]
        """rho_d, kg/m^3."""
        return self.characteristic_density_kg_m3

    def alpha(self, sigma: float, t: float) -> float:
        """Eq 3 (see :func:`log_alpha`)."""
        return math.exp(log_alpha(sigma, t))

    def pressure(self, sigma: float, t: float) -> float:
        """Eq 1."""
        return math.exp(sigma) * t * (1.0 + self.alpha(sigma, t))

    def enthalpy(self, sigma: float, t: float) -> float:
        """Eq 2."""
        a = self.alpha(sigma, t)
        return (4.0 + a) * t + a

    @staticmethod
    def _phi_psi(a: float, t: float) -> tuple[float, float]:
        w = a * (1.0 - a) / (2.0 - a)
        return 1.0 + a + w / t, 3.0 + w / (t * t)

    def sound_speed_sq(self, sigma: float, t: float) -> float:
        """Eq 9."""
        a = self.alpha(sigma, t)
        phi, psi = self._phi_psi(a, t)
        return t * (2.0 / (2.0 - a) + phi * phi / psi)

    def frozen_sound_speed_sq(self, sigma: float, t: float) -> float:
        """(1 + alpha)(4 + alpha) T / 3 (Eqs 1-2 with alpha held)."""
        a = self.alpha(sigma, t)
        return (1.0 + a) * (4.0 + a) * t / 3.0

    def dlogt_dsigma(self, sigma: float, t: float) -> float:
        """Eq 8: phi / psi."""
        phi, psi = self._phi_psi(self.alpha(sigma, t), t)
        return phi / psi

    def temperature_from_pressure(self, sigma: float, p: float) -> float:
        """Eq 1 solved for T (alpha by Eq 3): T (1 + alpha) = p / rho, so T in [p/2rho, p/rho]."""
        q = p / math.exp(sigma)
        return _solve_log(lambda lt: math.log(math.exp(lt) * (1.0 + self.alpha(sigma, math.exp(
            lt)))) - math.log(q), math.log(q / 2.0), math.log(q))

    def temperature_from_enthalpy(self, sigma: float, i: float) -> float:
        """Eq 2 solved for T: 4T <= i <= 5T + 1."""
        lo = max((i - 1.0) / 5.0, 1e-12)
        return _solve_log(lambda lt: self.enthalpy(sigma, math.exp(lt)) - i, math.log(lo),
                          math.log(i / 4.0))


def _solve_log(f, lo: float, hi: float) -> float:
    """exp of the root of f(ln T) on [lo, hi] (both widened slightly for round-off)."""
    lo -= 1e-9
    hi += 1e-9
    return math.exp(brentq(f, lo, hi, xtol=1e-15, rtol=1e-15, maxiter=200))


@dataclass(frozen=True)
class PerfectGas(GasModel):
    """A calorically perfect gas with ratio of specific heats ``gamma``.

    Reduced by ``temperature_unit_k`` and ``density_unit_kg_m3`` (the free
    stream's, by the solvers): p = rho T, i = gamma T / (gamma - 1),
    c^2 = gamma T, ln T = (gamma - 1) ln rho + const along an isentrope.
    """

    name: str
    gamma: float
    gas_constant_j_kgk: float  # type: ignore[misc]
    temperature_unit_k: float = 1.0  # type: ignore[misc]
    density_unit_kg_m3: float = 1.0  # type: ignore[misc]

    def __post_init__(self) -> None:
        if not (1.0 < self.gamma <= 5.0 / 3.0 + 1e-12):
            # ConfigError (a ValueError): the CLI reports it beside its other problems
            raise ConfigError(f"gamma = {self.gamma!r} is out of range; allowed (1, 5/3]")

    def alpha(self, sigma: float, t: float) -> float:
        """No dissociation."""
        return 0.0

    def pressure(self, sigma: float, t: float) -> float:
        """p = rho T."""
        return math.exp(sigma) * t

    def enthalpy(self, sigma: float, t: float) -> float:
        """gamma T / (gamma - 1)."""
        return self.gamma * t / (self.gamma - 1.0)

    def sound_speed_sq(self, sigma: float, t: float) -> float:
        """gamma T."""
        return self.gamma * t

    def frozen_sound_speed_sq(self, sigma: float, t: float) -> float:
        """gamma T (nothing to freeze)."""
        return self.gamma * t

    def dlogt_dsigma(self, sigma: float, t: float) -> float:
        """gamma - 1."""
        return self.gamma - 1.0

    def temperature_from_pressure(self, sigma: float, p: float) -> float:
        """p / rho."""
        return p / math.exp(sigma)

    def temperature_from_enthalpy(self, sigma: float, i: float) -> float:
        """(gamma - 1) i / gamma."""
        return (self.gamma - 1.0) * i / self.gamma

    def with_reference(self, temperature_k: float, density_kg_m3: float) -> PerfectGas:
        """The same gas reduced by another reference state."""
        return PerfectGas(self.name, self.gamma, self.gas_constant_j_kgk, temperature_k,
                          density_kg_m3)


_GAS_FIELDS = [
    Field("dissociation_temperature", "temperature", 100.0, 1e6, open_minimum=True,
          description="theta_d"),
    Field("characteristic_density", "density", 0.0, 1e7, open_minimum=True,
          description="rho_d"),
    Field("molar_mass", "molar_mass", 0.0, 1000.0, open_minimum=True,
          description="of the undissociated molecule"),
]


def available_gases() -> list[str]:
    """Names of the gases in ``configs/gases``."""
    return sorted(p.stem for p in configs_dir("gases").glob("*.toml"))


def load_gas(name: str) -> LighthillGas:
    """A dissociating gas from ``configs/gases/NAME.toml``.

    Raises
    ------
    ConfigError
        Unknown gas, or every bad key of its file.
    """
    path = configs_dir("gases") / f"{name}.toml"
    if not Path(path).is_file():
        raise ConfigError(f"unknown gas '{name}'; valid: {', '.join(available_gases())}, "
                          "perfect")
    raw = load_toml(path)
    raw.pop("description", None)
    problems: list[str] = []
    v = parse_table(raw, _GAS_FIELDS, f"gas {name}", problems)
    if problems:
        raise ConfigError(problems)
    return LighthillGas(name, v["dissociation_temperature"], v["characteristic_density"],
                        v["molar_mass"])

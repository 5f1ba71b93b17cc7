"""Planetary atmospheres behind one small interface.

Every model is an :class:`AtmosphereModel` (a NamedTuple of scalars and 1-D
float arrays, so the same value is an argument of interpreted and
``numba.njit``-compiled code) evaluated by the scalar function
:func:`atmosphere_state` at a *geometric* altitude. Four kinds:

``exponential``
    rho = rho0 exp(-beta h) (second note, Eq 2), isothermal at T = g/(R beta).
``two_layer``
    Kaplan's models G-J (Table 2, docs/reference.md section 2): a troposphere with a
    linear temperature fall to the tropopause, rho = rho_s (T/T_s)^(k-1),
    k = g/(R L), under an isothermal stratosphere rho = rho_art exp(-beta h),
    beta = g/(R T_strat).
``layered``
    A standard atmosphere defined by linear segments of temperature in
    geopotential altitude (US Standard Atmosphere 1962), hydrostatic in each.
``tabulated``
    A CSV profile (GRAM-style): log-linear in density and pressure, linear in
    temperature between rows.

Definitions live in ``configs/atmospheres/*.toml``; adding one needs no code.
Each two-layer model ``X`` also provides ``X-exp``: its stratosphere's
"artificial" exponential extended to the surface.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from sim.config import ConfigError, Field, configs_dir, load_toml, parse_table
from sim.csv_input import LISTED, check_increasing, numeric_columns, read_csv_rows
from sim.physics.planet import Planet, load_planet
from sim.units import UNIT_FAMILIES, UNIVERSAL_GAS_CONSTANT_J_KMOLK


class AtmosphereKind(IntEnum):
    """Kinds of atmosphere model (values are part of the compiled interface)."""

    EXPONENTIAL = 0
    TWO_LAYER = 1
    LAYERED = 2
    TABULATED = 3


class AtmosphereModel(NamedTuple):
    """Numbers of one atmosphere model, SI: scalars only. Unused fields hold 0.

    A layered or tabulated model's rows live in a flat float64 array beside it
    (:attr:`Atmosphere.table`, or a plant's packed tables), ``table_rows`` rows
    of :data:`TABLE_WIDTH` values from ``table_offset``: layered (base
    geopotential m, base temperature K, lapse K/m, base pressure Pa); tabulated
    (altitude m, ln density, ln pressure, temperature K). Keeping arrays out of
    the NamedTuple is what makes a compiled call on it cheap (docs/campaigns.md).
    """

    kind: int
    gas_constant_j_kgk: float
    gamma: float
    gravity_mps2: float
    #: exponential rho0, or the two-layer model's artificial surface density
    reference_density_kg_m3: float
    beta_per_m: float
    #: exponential / stratosphere temperature
    isothermal_temperature_k: float
    surface_temperature_k: float
    surface_pressure_pa: float
    surface_density_kg_m3: float
    lapse_rate_k_per_m: float
    #: k = g / (R L), the troposphere's polytropic exponent
    polytropic_exponent: float
    tropopause_altitude_m: float
    geopotential_radius_m: float
    table_offset: int
    table_rows: int


#: Values per row of a layered or tabulated model's table.
TABLE_WIDTH = 4


def atmosphere_state(
    model: AtmosphereModel, tables: np.ndarray, altitude_m: float
) -> tuple[float, float, float, float]:
    """Density, pressure, temperature and speed of sound at a geometric altitude.

    Scalar and numba-compatible. It does not validate the altitude: outside a
    model's range the formulas are extended (layered: last layer; tabulated: the
    end segments' log-linear trend). Callers that take user input check the
    range first with :meth:`Atmosphere.check_altitude`.

    Parameters
    ----------
    model : AtmosphereModel
        The model.
    tables : numpy.ndarray
        Flat float64 array holding the model's rows at ``model.table_offset``
        (any array, e.g. ``Atmosphere.table``, for the kinds without rows).
    altitude_m : float
        Geometric altitude above the reference surface, m.

    Returns
    -------
    tuple of float
        (density kg/m^3, pressure Pa, temperature K, speed of sound m/s).
    """
    kind = model.kind
    if kind <= 1:
        return analytic_state(model, altitude_m)
    if kind == 2:
        density, pressure, temperature = layered_state(model, tables, altitude_m)
    else:
        density, pressure, temperature = tabulated_state(model, tables, altitude_m)
    sound_speed = math.sqrt(model.gamma * model.gas_constant_j_kgk * temperature)
    return density, pressure, temperature, sound_speed


def analytic_state(model: AtmosphereModel,
                   altitude_m: float) -> tuple[float, float, float, float]:
    """:func:`atmosphere_state` of the kinds without rows (exponential, two-layer).

    The closed loop calls it directly for those kinds: it takes no array, so the
    compiled loop does not reference-count the tables for it (docs/campaigns.md).
    """
    r_gas = model.gas_constant_j_kgk
    if model.kind == 1 and altitude_m < model.tropopause_altitude_m:
        temperature = model.surface_temperature_k - model.lapse_rate_k_per_m * altitude_m
        theta = temperature / model.surface_temperature_k
        k = model.polytropic_exponent
        density = model.surface_density_kg_m3 * theta ** (k - 1.0)
        pressure = model.surface_pressure_pa * theta**k
    else:
        temperature = model.isothermal_temperature_k
        density = model.reference_density_kg_m3 * math.exp(-model.beta_per_m * altitude_m)
        pressure = density * r_gas * temperature
    sound_speed = math.sqrt(model.gamma * r_gas * temperature)
    return density, pressure, temperature, sound_speed


def layered_state(model: AtmosphereModel, tables: np.ndarray,
                  altitude_m: float) -> tuple[float, float, float]:
    """(density kg/m^3, pressure Pa, temperature K) of a layered model (kind 2).

    Hydrostatic in each linear-temperature layer of geopotential altitude;
    the last layer extends upward.
    """
    r_gas = model.gas_constant_j_kgk
    r0 = model.geopotential_radius_m
    geopotential = r0 * altitude_m / (r0 + altitude_m)
    off = model.table_offset
    i = 0
    for j in range(1, model.table_rows):
        if geopotential >= tables[off + 4 * j]:
            i = j
    row = off + 4 * i
    base_t = float(tables[row + 1])
    lapse = float(tables[row + 2])
    dh = geopotential - float(tables[row])
    temperature = base_t + lapse * dh
    if lapse == 0.0:
        pressure = float(tables[row + 3]) * math.exp(
            -model.gravity_mps2 * dh / (r_gas * base_t)
        )
    else:
        pressure = float(tables[row + 3]) * (base_t / temperature) ** (
            model.gravity_mps2 / (r_gas * lapse)
        )
    density = pressure / (r_gas * temperature)
    return density, pressure, temperature


def tabulated_state(model: AtmosphereModel, tables: np.ndarray,
                    altitude_m: float) -> tuple[float, float, float]:
    """(density kg/m^3, pressure Pa, temperature K) of a tabulated model (kind 3):
    log-linear in density and pressure, linear in temperature, end segments
    extended."""
    off = model.table_offset
    lo = 0
    hi = model.table_rows - 1
    # bisection: the segment [lo, lo+1] that holds the altitude (end
    # segments extended outside the table)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if altitude_m >= tables[off + 4 * mid]:
            lo = mid
        else:
            hi = mid
    a = off + 4 * lo
    b = off + 4 * hi
    h0 = float(tables[a])
    w = (altitude_m - h0) / (float(tables[b]) - h0)
    density = math.exp(
        float(tables[a + 1]) + w * (float(tables[b + 1]) - float(tables[a + 1]))
    )
    pressure = math.exp(
        float(tables[a + 2]) + w * (float(tables[b + 2]) - float(tables[a + 2]))
    )
    temperature = float(tables[a + 3]) + w * (float(tables[b + 3]) - float(tables[a + 3]))
    return density, pressure, temperature


@dataclass(frozen=True)
class Atmosphere:
    """A named atmosphere: its model, its valid range and where it came from.

    Attributes
    ----------
    name : str
        Registry name (``"G"``, ``"G-exp"``, ``"us1962"``).
    model : AtmosphereModel
        The numbers, SI.
    table : numpy.ndarray
        The model's rows, flat (see :class:`AtmosphereModel`); empty for the
        exponential and two-layer kinds.
    planet : Planet
        The planet it belongs to.
    min_altitude_m, max_altitude_m : float
        Range in which the model is defined (m, geometric).
    description, source : str
        Provenance.
    printed : dict
        Values printed in the source for comparison (config keys, paper units).
    """

    name: str
    model: AtmosphereModel
    planet: Planet
    min_altitude_m: float
    max_altitude_m: float
    table: np.ndarray = field(default_factory=lambda: np.zeros(0))
    description: str = ""
    source: str = ""
    printed: dict[str, float] = field(default_factory=dict)

    @property
    def kind(self) -> AtmosphereKind:
        """The model kind."""
        return AtmosphereKind(self.model.kind)

    def check_altitude(self, altitude_m: float, what: str = "altitude") -> None:
        """Raise :class:`ConfigError` if an altitude is outside the model's range.

        Parameters
        ----------
        altitude_m : float
            Geometric altitude, m.
        what : str
            Name of the quantity for the message.
        """
        if not math.isfinite(altitude_m):
            raise ConfigError(f"{what} = {altitude_m!r} m is not finite")
        if not (self.min_altitude_m <= altitude_m <= self.max_altitude_m):
            raise ConfigError(
                f"{what} = {altitude_m:.6g} m is outside atmosphere '{self.name}' "
                f"(allowed [{self.min_altitude_m:.6g}, {self.max_altitude_m:.6g}] m"
                + ("; below the surface" if altitude_m < self.min_altitude_m else "")
                + ")"
            )

    def state(self, altitude_m: float) -> tuple[float, float, float, float]:
        """Checked (density kg/m^3, pressure Pa, temperature K, sound speed m/s)."""
        self.check_altitude(altitude_m)
        return atmosphere_state(self.model, self.table, float(altitude_m))

    def density(self, altitude_m: float) -> float:
        """Density, kg/m^3, at a geometric altitude in m."""
        return self.state(altitude_m)[0]

    def pressure(self, altitude_m: float) -> float:
        """Pressure, Pa, at a geometric altitude in m."""
        return self.state(altitude_m)[1]

    def temperature(self, altitude_m: float) -> float:
        """Temperature, K, at a geometric altitude in m."""
        return self.state(altitude_m)[2]

    def speed_of_sound(self, altitude_m: float) -> float:
        """Speed of sound, m/s, at a geometric altitude in m."""
        return self.state(altitude_m)[3]


# ---------------------------------------------------------------- registry


def atmosphere_files() -> dict[str, Path]:
    """Registry name -> TOML file for every ``configs/atmospheres/*.toml``."""
    folder = configs_dir("atmospheres")
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def available_atmospheres() -> list[str]:
    """All names :func:`load_atmosphere` accepts, including derived ``X-exp``."""
    names = []
    for name, path in atmosphere_files().items():
        names.append(name)
        try:
            kind = load_toml(path, record=False).get("kind")
        except ConfigError:
            continue
        if kind == "two_layer":
            names.append(f"{name}-exp")
    return names


def load_atmosphere(name_or_path: str | Path) -> Atmosphere:
    """Load an atmosphere by registry name or by TOML path.

    Parameters
    ----------
    name_or_path : str or Path
        A registry name (``"J"``, ``"J-exp"``, ``"us1962"``) or a path to a TOML.

    Returns
    -------
    Atmosphere

    Raises
    ------
    ConfigError
        Unknown name (the valid ones are listed) or a bad definition (every
        problem listed).
    """
    text = str(name_or_path)
    if text.endswith(".toml") or os.sep in text:
        return _atmosphere_from_file(Path(text), Path(text).stem)
    files = atmosphere_files()
    if text in files:
        return _atmosphere_from_file(files[text], text)
    if text.endswith("-exp") and text[:-4] in files:
        base = _atmosphere_from_file(files[text[:-4]], text[:-4])
        if base.kind != AtmosphereKind.TWO_LAYER:
            raise ConfigError(f"atmosphere '{text}': '{text[:-4]}' is not a two-layer model")
        return artificial_exponential(base)
    raise ConfigError(
        f"unknown atmosphere '{text}'; valid: {', '.join(available_atmospheres())}"
    )


_COMMON = [
    Field("description", "text", required=False, default=""),
    Field("source", "text", required=False, default=""),
    Field("planet", "text", description="planet name in configs/planets"),
]
_GAS = [
    Field("molecular_weight", "molar_mass", 1.0, 400.0, description="mean molecular weight"),
    Field("universal_gas_constant", "molar_gas_constant", 8000.0, 8500.0, required=False,
          default=UNIVERSAL_GAS_CONSTANT_J_KMOLK, description="R*, J/(kmol K)"),
]
_SCHEMAS: dict[str, list[Field]] = {
    "exponential": [
        Field("surface_density", "density", 0.0, 1e3, open_minimum=True,
              description="rho0 of Eq 2"),
        Field("beta", "inverse_length", 0.0, 1.0, open_minimum=True,
              description="inverse scale height of Eq 2"),
        *_GAS,
        Field("gamma", "dimensionless", 1.0, 5.0 / 3.0, open_minimum=True,
              description="ratio of specific heats"),
        Field("max_altitude", "length", 0.0, 1e7, required=False, default=5e6),
    ],
    "two_layer": [
        Field("surface_pressure", "pressure", 0.0, 1e7, open_minimum=True),
        Field("surface_temperature", "temperature", 0.0, 2000.0, open_minimum=True),
        Field("stratosphere_temperature", "temperature", 0.0, 2000.0, open_minimum=True),
        Field("tropopause_altitude", "length", 0.0, 1e6, open_minimum=True),
        *_GAS,
        Field("gamma", "dimensionless", 1.0, 5.0 / 3.0, required=False, default=None,
              open_minimum=True,
              description="ratio of specific heats; default k/(k-1), the dry adiabat"),
        Field("max_altitude", "length", 0.0, 1e7, required=False, default=5e6),
    ],
    "layered": [
        Field("surface_pressure", "pressure", 0.0, 1e7, open_minimum=True),
        Field("surface_temperature", "temperature", 0.0, 2000.0, open_minimum=True),
        *_GAS,
        Field("gamma", "dimensionless", 1.0, 5.0 / 3.0, open_minimum=True),
        Field("geopotential_radius", "length", 1e5, 1e8),
        Field("layers_geopotential_km_lapse_k_per_km", "table", -50.0, 50.0,
              description="rows [base geopotential altitude km, lapse rate dT/dH K/km]"),
        Field("top_geopotential_altitude", "length", 0.0, 1e6, open_minimum=True),
    ],
    "tabulated": [
        Field("profile_csv", "text", description="CSV file, relative to the TOML"),
        *_GAS,
        Field("gamma", "dimensionless", 1.0, 5.0 / 3.0, open_minimum=True),
    ],
}


def _atmosphere_from_file(path: Path, name: str) -> Atmosphere:
    raw = load_toml(path)
    context = f"atmosphere '{name}' ({path})"
    problems: list[str] = []
    kind = raw.get("kind")
    if kind not in _SCHEMAS:
        raise ConfigError(
            f"{context}: 'kind' = {kind!r} is not one of "
            + ", ".join(repr(k) for k in _SCHEMAS)
        )
    printed = raw.get("printed", {})
    if not isinstance(printed, dict):
        problems.append(f"{context}: [printed] must be a table")
        printed = {}
    for key, value in printed.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            problems.append(f"{context}: printed '{key}' must be a number, got {value!r}")
    values = parse_table(raw, _COMMON + _SCHEMAS[kind], context, problems,
                         ignore=("kind", "printed"))
    planet: Planet | None = None
    if values.get("planet") is not None:
        try:
            planet = load_planet(values["planet"])
        except ConfigError as exc:
            problems.extend(f"{context}: {p}" for p in exc.problems)
    if problems or planet is None:
        raise ConfigError(problems or [f"{context}: missing planet"])
    builder = {
        "exponential": _build_exponential,
        "two_layer": _build_two_layer,
        "layered": _build_layered,
        "tabulated": _build_tabulated,
    }[kind]
    model, table, lo, hi = builder(values, planet, path, context)
    return Atmosphere(
        name=name,
        model=model,
        planet=planet,
        min_altitude_m=lo,
        max_altitude_m=hi,
        table=table,
        description=values["description"],
        source=values["source"],
        printed={str(k): float(v) for k, v in printed.items()},
    )


def _gas_constant(values: dict[str, Any]) -> float:
    return values["universal_gas_constant"] / values["molecular_weight"]


def _blank(kind: int, r_gas: float, gamma: float, g: float) -> dict[str, Any]:
    return dict(
        kind=kind, gas_constant_j_kgk=r_gas, gamma=gamma, gravity_mps2=g,
        reference_density_kg_m3=0.0, beta_per_m=0.0, isothermal_temperature_k=0.0,
        surface_temperature_k=0.0, surface_pressure_pa=0.0, surface_density_kg_m3=0.0,
        lapse_rate_k_per_m=0.0, polytropic_exponent=0.0, tropopause_altitude_m=0.0,
        geopotential_radius_m=0.0,
        table_offset=0, table_rows=0,
    )


def exponential_model(
    surface_density_kg_m3: float,
    beta_per_m: float,
    gas_constant_j_kgk: float,
    gamma: float,
    gravity_mps2: float,
) -> AtmosphereModel:
    """An exponential atmosphere, Eq 2, isothermal at T = g/(R beta).

    Parameters
    ----------
    surface_density_kg_m3 : float
        rho0, kg/m^3.
    beta_per_m : float
        Inverse scale height beta, 1/m.
    gas_constant_j_kgk : float
        Specific gas constant R, J/(kg K).
    gamma : float
        Ratio of specific heats.
    gravity_mps2 : float
        Gravity that makes the profile hydrostatic, m/s^2.
    """
    d = _blank(0, gas_constant_j_kgk, gamma, gravity_mps2)
    d.update(
        reference_density_kg_m3=surface_density_kg_m3,
        beta_per_m=beta_per_m,
        isothermal_temperature_k=gravity_mps2 / (gas_constant_j_kgk * beta_per_m),
    )
    return AtmosphereModel(**d)


def _build_exponential(
    values: dict[str, Any], planet: Planet, path: Path, context: str
) -> tuple[AtmosphereModel, np.ndarray, float, float]:
    model = exponential_model(
        values["surface_density"], values["beta"], _gas_constant(values), values["gamma"],
        planet.surface_gravity_mps2,
    )
    return model, np.zeros(0), 0.0, values["max_altitude"]


def two_layer_model(
    surface_pressure_pa: float,
    surface_temperature_k: float,
    stratosphere_temperature_k: float,
    tropopause_altitude_m: float,
    gas_constant_j_kgk: float,
    gravity_mps2: float,
    gamma: float | None = None,
) -> AtmosphereModel:
    """Kaplan's two-layer model from Table 2's inputs (docs/reference.md section 2).

    Parameters
    ----------
    surface_pressure_pa, surface_temperature_k : float
        p_s (Pa) and T_s (K).
    stratosphere_temperature_k : float
        Isothermal stratosphere temperature T_strat, K.
    tropopause_altitude_m : float
        h_trop, m.
    gas_constant_j_kgk : float
        R = R*/M, J/(kg K).
    gravity_mps2 : float
        g, m/s^2 (constant with altitude, as in the paper).
    gamma : float, optional
        Ratio of specific heats; default k/(k-1), the dry adiabat the lapse
        rate implies.

    Notes
    -----
    L = (T_s - T_strat)/h_trop, k = g/(R L), rho_s = p_s/(R T_s),
    beta = g/(R T_strat), rho_art = rho_s (T_strat/T_s)^(k-1) exp(beta h_trop).
    """
    if stratosphere_temperature_k >= surface_temperature_k:
        raise ConfigError(
            f"stratosphere temperature {stratosphere_temperature_k:.6g} K must be below the "
            f"surface temperature {surface_temperature_k:.6g} K (the troposphere cools upward)"
        )
    lapse = (surface_temperature_k - stratosphere_temperature_k) / tropopause_altitude_m
    k = gravity_mps2 / (gas_constant_j_kgk * lapse)
    if k <= 1.0:
        raise ConfigError(
            f"lapse rate {lapse:.6g} K/m exceeds g/R = {gravity_mps2 / gas_constant_j_kgk:.6g} K/m:"
            " density would increase with altitude"
        )
    surface_density = surface_pressure_pa / (gas_constant_j_kgk * surface_temperature_k)
    beta = gravity_mps2 / (gas_constant_j_kgk * stratosphere_temperature_k)
    rho_trop = surface_density * (stratosphere_temperature_k / surface_temperature_k) ** (k - 1.0)
    d = _blank(1, gas_constant_j_kgk, k / (k - 1.0) if gamma is None else gamma, gravity_mps2)
    d.update(
        reference_density_kg_m3=rho_trop * math.exp(beta * tropopause_altitude_m),
        beta_per_m=beta,
        isothermal_temperature_k=stratosphere_temperature_k,
        surface_temperature_k=surface_temperature_k,
        surface_pressure_pa=surface_pressure_pa,
        surface_density_kg_m3=surface_density,
        lapse_rate_k_per_m=lapse,
        polytropic_exponent=k,
        tropopause_altitude_m=tropopause_altitude_m,
    )
    return AtmosphereModel(**d)


def _build_two_layer(
    values: dict[str, Any], planet: Planet, path: Path, context: str
) -> tuple[AtmosphereModel, np.ndarray, float, float]:
    try:
        model = two_layer_model(
            values["surface_pressure"], values["surface_temperature"],
            values["stratosphere_temperature"], values["tropopause_altitude"],
            _gas_constant(values), planet.surface_gravity_mps2, values["gamma"],
        )
    except ConfigError as exc:
        raise ConfigError([f"{context}: {p}" for p in exc.problems]) from None
    return model, np.zeros(0), 0.0, values["max_altitude"]


def artificial_exponential(atmosphere: Atmosphere) -> Atmosphere:
    """The exponential that extends a two-layer model's stratosphere to h = 0.

    Parameters
    ----------
    atmosphere : Atmosphere
        A two-layer (Kaplan) atmosphere.

    Returns
    -------
    Atmosphere
        ``rho_art exp(-beta h)`` at the stratosphere temperature, named ``X-exp``.
    """
    m = atmosphere.model
    model = exponential_model(
        m.reference_density_kg_m3, m.beta_per_m, m.gas_constant_j_kgk, m.gamma, m.gravity_mps2
    )
    return Atmosphere(
        name=f"{atmosphere.name}-exp",
        model=model,
        planet=atmosphere.planet,
        min_altitude_m=atmosphere.min_altitude_m,
        max_altitude_m=atmosphere.max_altitude_m,
        description=f"artificial exponential of {atmosphere.name}: its stratosphere extended "
        "to the surface",
        source=atmosphere.source,
    )


def _build_layered(
    values: dict[str, Any], planet: Planet, path: Path, context: str
) -> tuple[AtmosphereModel, np.ndarray, float, float]:
    rows_km, lapses_k_per_km = values["layers_geopotential_km_lapse_k_per_km"]
    if rows_km[0] != 0.0:
        raise ConfigError(f"{context}: the first layer must start at 0 km geopotential")
    top_m = values["top_geopotential_altitude"]
    if top_m <= rows_km[-1] * 1000.0:
        raise ConfigError(
            f"{context}: top_geopotential_altitude must lie above the last layer base"
        )
    r_gas = _gas_constant(values)
    g = planet.surface_gravity_mps2
    bases = np.array(rows_km) * 1000.0
    lapses = np.array(lapses_k_per_km) / 1000.0
    temps = np.empty_like(bases)
    press = np.empty_like(bases)
    temps[0] = values["surface_temperature"]
    press[0] = values["surface_pressure"]
    # base values follow from the surface by integrating each layer to the next
    for i in range(1, bases.size):
        dh = bases[i] - bases[i - 1]
        temps[i] = temps[i - 1] + lapses[i - 1] * dh
        if temps[i] <= 0.0:
            raise ConfigError(f"{context}: temperature falls to {temps[i]:.6g} K at layer {i}")
        if lapses[i - 1] == 0.0:
            press[i] = press[i - 1] * math.exp(-g * dh / (r_gas * temps[i - 1]))
        else:
            press[i] = press[i - 1] * (temps[i - 1] / temps[i]) ** (g / (r_gas * lapses[i - 1]))
    r0 = values["geopotential_radius"]
    d = _blank(2, r_gas, values["gamma"], g)
    d.update(
        geopotential_radius_m=r0,
        table_rows=int(bases.size),
        surface_temperature_k=float(temps[0]),
        surface_pressure_pa=float(press[0]),
    )
    top_geometric = r0 * top_m / (r0 - top_m)
    table = np.column_stack([bases, temps, lapses, press]).ravel()
    return AtmosphereModel(**d), table, 0.0, top_geometric


_CSV_COLUMNS = {
    "altitude": "length",
    "density": "density",
    "pressure": "pressure",
    "temperature": "temperature",
}


def read_profile_csv(path: Path) -> dict[str, np.ndarray]:
    """Read a tabulated atmosphere profile.

    The header names each column with its unit suffix, e.g.
    ``altitude_km,density_kg_m3,pressure_pa,temperature_k``; rows are in
    strictly increasing altitude. Lines starting with ``#`` are comments.

    Parameters
    ----------
    path : Path
        CSV file.

    Returns
    -------
    dict
        ``altitude_m``, ``density_kg_m3``, ``pressure_pa``, ``temperature_k`` arrays (SI).
    """
    header, rows = read_csv_rows(path)
    if len(rows) < 2:
        raise ConfigError(f"{path}: need a header and at least two rows")
    columns: dict[str, tuple[str, float]] = {}
    problems: list[str] = []
    for name in header:
        for base, family in _CSV_COLUMNS.items():
            if name.startswith(base + "_"):
                suffix = name[len(base) + 1:]
                if suffix in UNIT_FAMILIES[family]:
                    columns[base] = (name, UNIT_FAMILIES[family][suffix])
                    break
                problems.append(
                    f"{path}: column '{name}' has unknown unit '{suffix}'; allowed: "
                    + ", ".join(UNIT_FAMILIES[family])
                )
                break
        else:
            problems.append(f"{path}: unknown column '{name}'; need altitude, density, "
                            "pressure, temperature with unit suffixes")
    for base in _CSV_COLUMNS:
        if base not in columns and not any(f"column '{base}_" in p for p in problems):
            problems.append(f"{path}: missing column '{base}_<unit>'")
    if problems:
        raise ConfigError(problems)
    raw = numeric_columns(path, header, rows, {name: True for name, _ in columns.values()},
                          problems)
    out = {base: raw[name] * factor for base, (name, factor) in columns.items()}
    for base in ("density", "pressure", "temperature"):
        name = columns[base][0]
        for k in np.flatnonzero(out[base] <= 0.0)[:LISTED]:  # NaN: already named
            problems.append(f"{path}: line {rows[k][0]} {name} = {raw[name][k]:g} must be "
                            "positive")
    if np.all(np.isfinite(out["altitude"])):
        check_increasing(path, out["altitude"], rows, problems, what="altitude", unit="m")
    if problems:
        raise ConfigError(problems)
    alt = out["altitude"]
    return {
        "altitude_m": alt,
        "density_kg_m3": np.array(out["density"]),
        "pressure_pa": np.array(out["pressure"]),
        "temperature_k": np.array(out["temperature"]),
    }


def _build_tabulated(
    values: dict[str, Any], planet: Planet, path: Path, context: str
) -> tuple[AtmosphereModel, np.ndarray, float, float]:
    csv_path = (path.parent / values["profile_csv"]).resolve()
    prof = read_profile_csv(csv_path)
    d = _blank(3, _gas_constant(values), values["gamma"], planet.surface_gravity_mps2)
    d.update(table_rows=int(prof["altitude_m"].size))
    table = np.column_stack([prof["altitude_m"], np.log(prof["density_kg_m3"]),
                             np.log(prof["pressure_pa"]), prof["temperature_k"]]).ravel()
    return (AtmosphereModel(**d), table, float(prof["altitude_m"][0]),
            float(prof["altitude_m"][-1]))


def atmosphere_schemas() -> dict[str, list[Field]]:
    """The keys of an atmosphere file by its ``kind`` (the common keys first), for the
    configs reference (``docs/configs.md``)."""
    return {kind: [*_COMMON, *fields] for kind, fields in _SCHEMAS.items()}

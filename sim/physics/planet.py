"""Planets: radius and gravity, read from ``configs/planets/*.toml``."""

from __future__ import annotations

from dataclasses import dataclass

from sim.config import ConfigError, Field, configs_dir, load_toml, parse_table


@dataclass(frozen=True)
class Planet:
    """A spherical, non-rotating planet.

    Attributes
    ----------
    name : str
        Registry name.
    radius_m : float
        Mean radius used for trajectories, m.
    surface_gravity_mps2 : float
        g at the surface, m/s^2; also the gravity that makes the planet's
        atmosphere models hydrostatic.
    description : str
        Provenance.
    """

    name: str
    radius_m: float
    surface_gravity_mps2: float
    description: str = ""


_FIELDS = [
    Field("radius", "length", 1e5, 1e8, description="mean radius"),
    Field("surface_gravity", "acceleration", 0.0, 100.0, open_minimum=True),
    Field("description", "text", required=False, default=""),
]


def available_planets() -> list[str]:
    """Names of the planets in ``configs/planets``."""
    return sorted(p.stem for p in configs_dir("planets").glob("*.toml"))


def load_planet(name: str) -> Planet:
    """Load a planet by name.

    Parameters
    ----------
    name : str
        Stem of a file in ``configs/planets``.

    Raises
    ------
    ConfigError
        Unknown planet (valid names listed) or bad keys.
    """
    path = configs_dir("planets") / f"{name}.toml"
    if not path.is_file():
        raise ConfigError(f"unknown planet '{name}'; valid: {', '.join(available_planets())}")
    problems: list[str] = []
    v = parse_table(load_toml(path), _FIELDS, f"planet '{name}' ({path})", problems)
    if problems:
        raise ConfigError(problems)
    return Planet(name, v["radius"], v["surface_gravity"], v["description"])

"""Planets: radius and gravity, read from ``configs/planets/*.toml``."""

from __future__ import annotations

from dataclasses import dataclass

from sim.config import ConfigError, Field, configs_dir, load_toml, parse_table


@dataclass(frozen=True)
class Planet:
    """A spherical planet, with its rotation and oblateness where its file gives them.

    The 3-DOF flies over the sphere without rotation (the planar model);
    :mod:`sim.physics.frames` uses the rotation rate to convert an inertial entry
    state to the planet-relative one.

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
    rotation_rate_rad_s : float
        Sidereal rotation rate, rad/s, eastward positive (0: not rotating, as the
        1965 note's Mars).
    j2 : float
        Second zonal harmonic of gravity, dimensionless (0: a point mass).
    """

    name: str
    radius_m: float
    surface_gravity_mps2: float
    description: str = ""
    rotation_rate_rad_s: float = 0.0
    j2: float = 0.0


_FIELDS = [
    Field("radius", "length", 1e5, 1e8, description="mean radius"),
    Field("surface_gravity", "acceleration", 0.0, 100.0, open_minimum=True),
    Field("description", "text", required=False, default=""),
    Field("rotation_rate", "angular_rate", -1e-2, 1e-2, required=False, default=0.0,
          description="sidereal rotation rate, eastward positive (absent: not rotating)"),
    Field("j2", "dimensionless", 0.0, 0.1, required=False, default=0.0,
          description="second zonal harmonic of gravity (absent: 0)"),
]


def planet_schema() -> list[Field]:
    """The keys of a planet file, for the configs reference (``docs/configs.md``)."""
    return list(_FIELDS)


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
    return Planet(name=name, radius_m=v["radius"], surface_gravity_mps2=v["surface_gravity"],
                  description=v["description"], rotation_rate_rad_s=v["rotation_rate"],
                  j2=v["j2"])

"""A flown entry's data: its entry states, vehicle, datums, drag and records.

A flown entry is a folder of ``configs/flown`` (``configs/flown/pathfinder``):
``flight.toml`` (the numbers, each with its source) and two CSV files, the
measured axial acceleration and the reconstructed trajectory with the atmosphere
measured on the way down. :func:`load_flown` reads and checks all three, naming
every problem at once.

Clocks and datums are the data's own and are converted here, once:

* the CSV files keep the archive's clock; ``FlownEntry.archive_time_s`` turns a
  time after the entry interface (the epoch of ``[entry]``) into it;
* the archive's radii are moved into the frame of the flown entry state by
  ``[datum] archive_radius_offset_km``; the ground at the site is the archive's
  zero there (:attr:`FlownEntry.ground_radius_m`).

The acceleration record is read as any measured record is
(:func:`sim.sensors.record.read_accel_record`, also what ``chute run
--accel-record`` reads).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from sim.config import ConfigError, Field, configs_dir, load_toml, parse_table
from sim.csv_input import LISTED, check_increasing, numeric_columns, read_csv_rows
from sim.physics.frames import EntryState, inertial_to_relative
from sim.physics.planet import Planet, load_planet
from sim.sensors.record import AccelRecord, read_accel_record


class Reconstruction(NamedTuple):
    """The reconstructed trajectory and the measured atmosphere (archive clock and radii).

    Attributes
    ----------
    time_s : numpy.ndarray
        The archive's clock, s.
    radius_m : numpy.ndarray
        The archive's radius, m (above the flown frame by the datum offset).
    density_kg_m3, pressure_pa, temperature_k : numpy.ndarray
        The atmosphere measured there.
    speed_mps : numpy.ndarray
        The planet-relative speed integrated from the measured acceleration, m/s.
    """

    time_s: np.ndarray
    radius_m: np.ndarray
    density_kg_m3: np.ndarray
    pressure_pa: np.ndarray
    temperature_k: np.ndarray
    speed_mps: np.ndarray


@dataclass(frozen=True)
class Anchor:
    """An open reconstruction's published figures for the same entry."""

    name: str
    altitude_rms_m: float
    speed_rms_mps: float
    deceleration_rms_fraction: float
    peak_deceleration_mps2: float
    peak_time_s: float
    climatology_speed_rms_mps: float


@dataclass(frozen=True)
class FlownEntry:
    """Everything about one flown entry that :mod:`sim.flown` needs (built by keyword).

    Attributes
    ----------
    name, description : str
        The folder's name and one line of provenance.
    planet : Planet
        The planet (radius, gravity, rotation rate, J2).
    entry : EntryState
        The flown entry state in its published frame (``entry_frame``).
    entry_frame : str
        ``"inertial"`` or ``"relative"``.
    entry_epoch_utc, archive_entry_epoch_utc : str
        The two states' epochs.
    archive_entry : EntryState
        The archive's own (planet-relative) entry state, for the record.
    mass_kg, area_m2, knudsen_length_m : float
        Entry mass, reference area, the drag table's Knudsen length.
    entry_interface_archive_time_s : float
        The entry interface on the archive's clock, s.
    landing_site_radius_m, archive_radius_offset_m : float
        The archive's ground and how far its radii sit above the flown frame, m.
    gamma, gas_constant_j_kgk, collision_diameter_m : float
        The gas of the Mach and Knudsen numbers.
    cd_mach, cd_continuum, knudsen, cd_knudsen_increment : numpy.ndarray
        CD(Mach, Kn) = CD_c(Mach) + dCD(Kn).
    mortar_fire_s, measured_peak_mps2, measured_peak_time_s : float
        Published events, s after the entry interface.
    default_fsw : str
        The parameter set flown when none is given.
    anchor : Anchor
        The open reconstruction's figures.
    record : AccelRecord
        The measured acceleration (archive clock).
    reconstruction : Reconstruction
        The reconstructed trajectory and atmosphere (archive clock and radii).
    """

    name: str
    description: str
    planet: Planet
    entry: EntryState
    entry_frame: str
    entry_epoch_utc: str
    archive_entry: EntryState
    archive_entry_epoch_utc: str
    mass_kg: float
    area_m2: float
    knudsen_length_m: float
    entry_interface_archive_time_s: float
    landing_site_radius_m: float
    archive_radius_offset_m: float
    gamma: float
    gas_constant_j_kgk: float
    collision_diameter_m: float
    cd_mach: np.ndarray
    cd_continuum: np.ndarray
    knudsen: np.ndarray
    cd_knudsen_increment: np.ndarray
    mortar_fire_s: float
    measured_peak_mps2: float
    measured_peak_time_s: float
    default_fsw: str
    anchor: Anchor
    record: AccelRecord
    reconstruction: Reconstruction

    def archive_time_s(self, time_after_entry_s: float | np.ndarray) -> Any:
        """A time after the entry interface on the archive's clock, s."""
        return time_after_entry_s + self.entry_interface_archive_time_s

    def after_entry_s(self, archive_time_s: float | np.ndarray) -> Any:
        """An archive time as seconds after the entry interface."""
        return archive_time_s - self.entry_interface_archive_time_s

    @property
    def ground_radius_m(self) -> float:
        """The ground at the site in the flown frame, m: the archive's zero altitude."""
        return self.landing_site_radius_m - self.archive_radius_offset_m

    @property
    def relative_entry(self) -> EntryState:
        """The flown entry state relative to the rotating planet."""
        if self.entry_frame == "relative":
            return self.entry
        return inertial_to_relative(self.entry, self.planet.rotation_rate_rad_s)


_STATE_FIELDS = [
    Field("epoch_utc", "text", description="the state's epoch, UTC (ISO 8601)"),
    Field("frame", "text", choices=("inertial", "relative")),
    Field("radius", "length", 1e5, 1e8, open_minimum=True, description="from the centre"),
    Field("latitude", "angle", -math.pi / 2, math.pi / 2, open_minimum=True, open_maximum=True,
          description="planetocentric"),
    Field("longitude", "angle", -2.0 * math.pi, 2.0 * math.pi, description="east positive"),
    Field("velocity", "velocity", 0.0, 3e4, open_minimum=True),
    Field("flight_path_angle", "angle", -math.pi / 2, math.pi / 2, open_minimum=True,
          open_maximum=True),
    Field("heading", "angle", -2.0 * math.pi, 2.0 * math.pi, description="clockwise from north"),
]
_SECTIONS: dict[str, list[Field]] = {
    "": [Field("description", "text", description="one line: the vehicle, the date, the sources"),
         Field("planet", "text", description="a planet of configs/planets (its rotation and J2 "
                                             "are flown)"),
         Field("acceleration_csv", "text", description="the measured record, beside this file"),
         Field("reconstruction_csv", "text",
               description="the reconstructed trajectory and atmosphere, beside this file"),
         Field("default_fsw", "text", description="the parameter set flown when none is given")],
    "entry": _STATE_FIELDS,
    "archive_entry": _STATE_FIELDS,
    "vehicle": [Field("mass", "mass", 0.0, 1e6, open_minimum=True),
                Field("area", "area", 0.0, 1e4, open_minimum=True),
                Field("knudsen_length", "length", 0.0, 1e3, open_minimum=True)],
    "datum": [Field("entry_interface_archive_time", "time", -1e4, 1e4),
              Field("landing_site_radius", "length", 1e5, 1e8, open_minimum=True),
              Field("archive_radius_offset", "length", -1e5, 1e5)],
    "gas": [Field("gamma", "dimensionless", 1.0, 5.0 / 3.0, open_minimum=True),
            Field("molecular_weight", "molar_mass", 1.0, 1000.0),
            Field("collision_diameter", "length", 0.0, 1e-8, open_minimum=True)],
    "drag": [Field("cd_continuum", "table", 0.0, 10.0, open_minimum=True,
                   description="[Mach, CD_c] rows"),
             Field("cd_knudsen_increment", "table", -10.0, 10.0,
                   description="[Kn, dCD] rows")],
    "events": [Field("mortar_fire", "time", 0.0, 1e4, open_minimum=True),
               Field("measured_peak", "acceleration", 0.0, 1e4, open_minimum=True),
               Field("measured_peak_time", "time", 0.0, 1e4, open_minimum=True)],
    "anchor": [Field("name", "text"), Field("altitude_rms", "length", 0.0, 1e6),
               Field("speed_rms", "velocity", 0.0, 1e5),
               Field("deceleration_rms_fraction", "dimensionless", 0.0, 10.0),
               Field("peak_deceleration", "acceleration", 0.0, 1e4),
               Field("peak_time", "time", 0.0, 1e4),
               Field("climatology_speed_rms", "velocity", 0.0, 1e5)],
}
#: Ru, J/(kmol K) (CODATA 2018)
_UNIVERSAL_GAS_CONSTANT = 8314.462618


def flown_schema() -> dict[str, list[Field]]:
    """The keys of a ``flight.toml`` by table (top level first), for the configs reference."""
    return {k: list(v) for k, v in _SECTIONS.items()}


def flown_dirs() -> dict[str, Path]:
    """Registry name -> folder of every ``configs/flown/*/flight.toml``."""
    folder = configs_dir("flown")
    return {p.parent.name: p.parent for p in sorted(folder.glob("*/flight.toml"))}


def available_flown() -> list[str]:
    """The flown entries ``chute flown`` knows by name."""
    return list(flown_dirs())


def _state(values: dict[str, Any]) -> EntryState:
    return EntryState(radius_m=values["radius"], latitude_rad=values["latitude"],
                      longitude_rad=values["longitude"], speed_mps=values["velocity"],
                      flight_path_angle_rad=values["flight_path_angle"],
                      heading_rad=values["heading"])


def load_flown(name_or_path: str | Path) -> FlownEntry:
    """Read a flown entry by name (``pathfinder``) or by its folder or ``flight.toml``.

    Raises
    ------
    ConfigError
        Unknown name (the known ones listed), or every problem of the three files.
    """
    known = flown_dirs()
    text = str(name_or_path)
    if text in known:
        folder = known[text]
    else:
        p = Path(text)
        folder = p.parent if p.name == "flight.toml" else p
        if not (folder / "flight.toml").is_file():
            raise ConfigError(f"unknown flown entry '{text}'; known: "
                              f"{', '.join(known) or '(none)'}, or a folder holding a "
                              "flight.toml")
    path = folder / "flight.toml"
    doc = load_toml(path)
    problems: list[str] = []
    values: dict[str, dict[str, Any]] = {}
    for section, fields in _SECTIONS.items():
        table = doc if not section else doc.get(section)
        if not isinstance(table, dict):
            problems.append(f"{path}: missing table [{section}]")
            continue
        ignore = tuple(k for k in _SECTIONS if k) if not section else ()
        values[section] = parse_table(table, fields, f"{path} [{section or 'top'}]",
                                      problems, ignore=ignore)
    planet = None
    if "" in values and values[""].get("planet"):
        try:
            planet = load_planet(values[""]["planet"])
        except ConfigError as exc:
            problems.extend(exc.problems)
    record = reconstruction = None
    if "" in values:
        for key in ("acceleration_csv", "reconstruction_csv"):
            name = values[""].get(key)
            if name and not (folder / name).is_file():
                problems.append(f"{path}: {key} = {name!r}: no such file in {folder}")
        if not problems:
            try:
                record = read_accel_record(folder / values[""]["acceleration_csv"])
            except ConfigError as exc:
                problems.extend(exc.problems)
            try:
                reconstruction = read_reconstruction(folder / values[""]["reconstruction_csv"])
            except ConfigError as exc:
                problems.extend(exc.problems)
    if problems or planet is None or record is None or reconstruction is None:
        raise ConfigError(problems)
    top, gas, drag = values[""], values["gas"], values["drag"]
    mach, cd = drag["cd_continuum"]
    kn, dcd = drag["cd_knudsen_increment"]
    if kn[0] <= 0.0:
        raise ConfigError(f"{path} [drag]: cd_knudsen_increment's Kn must be > 0 (it is "
                          "interpolated in log10 Kn)")
    return FlownEntry(
        name=folder.name, description=top["description"], planet=planet,
        entry=_state(values["entry"]), entry_frame=values["entry"]["frame"],
        entry_epoch_utc=values["entry"]["epoch_utc"],
        archive_entry=_state(values["archive_entry"]),
        archive_entry_epoch_utc=values["archive_entry"]["epoch_utc"],
        mass_kg=values["vehicle"]["mass"], area_m2=values["vehicle"]["area"],
        knudsen_length_m=values["vehicle"]["knudsen_length"],
        entry_interface_archive_time_s=values["datum"]["entry_interface_archive_time"],
        landing_site_radius_m=values["datum"]["landing_site_radius"],
        archive_radius_offset_m=values["datum"]["archive_radius_offset"],
        gamma=gas["gamma"],
        gas_constant_j_kgk=_UNIVERSAL_GAS_CONSTANT / gas["molecular_weight"],
        collision_diameter_m=gas["collision_diameter"],
        cd_mach=np.array(mach), cd_continuum=np.array(cd), knudsen=np.array(kn),
        cd_knudsen_increment=np.array(dcd),
        mortar_fire_s=values["events"]["mortar_fire"],
        measured_peak_mps2=values["events"]["measured_peak"],
        measured_peak_time_s=values["events"]["measured_peak_time"],
        default_fsw=top["default_fsw"], anchor=_anchor(values["anchor"]),
        record=record, reconstruction=reconstruction)


def _anchor(v: dict[str, Any]) -> Anchor:
    return Anchor(name=v["name"], altitude_rms_m=v["altitude_rms"], speed_rms_mps=v["speed_rms"],
                  deceleration_rms_fraction=v["deceleration_rms_fraction"],
                  peak_deceleration_mps2=v["peak_deceleration"], peak_time_s=v["peak_time"],
                  climatology_speed_rms_mps=v["climatology_speed_rms"])


def read_reconstruction(path: str | Path) -> Reconstruction:
    """Read a reconstruction CSV: ``time_s, radius_km, density_kg_m3, pressure_pa,
    temperature_k, speed_mps`` (archive clock and radii); times increase, the atmosphere
    is positive.

    Raises
    ------
    ConfigError
        Every problem found.
    """
    p = Path(path)
    problems: list[str] = []
    header, rows = read_csv_rows(p)
    names = ("time_s", "radius_km", "density_kg_m3", "pressure_pa", "temperature_k", "speed_mps")
    cols = numeric_columns(p, header, rows, dict.fromkeys(names, True), problems)
    if not problems:
        if cols["time_s"].size < 2:
            problems.append(f"{p}: need at least two rows")
        else:
            check_increasing(p, cols["time_s"], rows, problems)
        for n in names[1:]:
            bad = np.flatnonzero(~(cols[n] > 0.0))
            for k in bad[:LISTED]:
                problems.append(f"{p}: line {rows[k][0]} {n} = {cols[n][k]:g} must be positive")
    if problems:
        raise ConfigError(problems)
    return Reconstruction(time_s=cols["time_s"], radius_m=cols["radius_km"] * 1000.0,
                          density_kg_m3=cols["density_kg_m3"], pressure_pa=cols["pressure_pa"],
                          temperature_k=cols["temperature_k"], speed_mps=cols["speed_mps"])

"""Closed-loop scenarios (``configs/scenarios/*.toml``), validated before a run.

A scenario is an entry case, an IMU model with its faults, the flight-software
parameter set, the parachute, the qualification box, the ground commands and
the run's stop conditions. A file may start from another with
``base = "NAME"``: tables merge key by key, arrays of tables (``commands``,
``faults``, ``imu.channels``) replace. Every key carries its unit; every
problem in a file is reported at once (key, value, unit, allowed range).

Fault windows may be timed from the entry state (``time_reference =
"entry"``) or from the time of the true peak deceleration T_pk
(``"peak"``), and a fault level may be a fraction of the true peak
(``value_peak_fraction``): the fault scenarios state their injections that way. The runner
resolves them from a fault-free reference trajectory of the same case.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from flightsw.parameters import Params
from flightsw.trigger import CommandId
from sim.config import (
    ConfigError,
    Field,
    configs_dir,
    load_toml,
    parse_table,
    relative_to_file,
)
from sim.fsw_config import check_fsw_values, load_fsw_values
from sim.physics.atmosphere import Atmosphere, load_atmosphere
from sim.physics.entry import EntryCase, entry_state_problems
from sim.physics.frames import EntryState, inertial_to_relative
from sim.physics.perturbation import DensityPerturbation
from sim.physics.planet import Planet
from sim.physics.vehicle import Vehicle, load_vehicle
from sim.sensors.imu import AOA_LAWS, FAULT_KINDS, AoaModel, ChannelModel
from sim.units import UNIT_FAMILIES

#: Default least dynamic pressure a deploy may happen in, Pa. Mission-specific: flown Mars
#: disk-gap-band deploys were in the 250-750 Pa class (Viking, MER, MSL), so 100 Pa is
#: well below any qualified inflation and far above the near vacuum of a deploy before
#: entry (about 1e-11 Pa at 318 km). A mission puts its canopy's own floor in
#: ``[qualification] min_dynamic_pressure_pa``.
MIN_DYNAMIC_PRESSURE_PA = 100.0

_TOP = [
    Field("description", "text", required=False, default=""),
    Field("base", "text", required=False, default=""),
    Field("atmosphere", "text", required=False, default="J"),
    Field("vehicle", "text", required=False, default="paper_capsule"),
    Field("fsw", "text", required=False, default="default"),
    Field("seed", "dimensionless", 0, 2**63 - 1, required=False, default=1, integer=True),
    Field("run", "dimensionless", 0, 2**31 - 1, required=False, default=0, integer=True),
]
#: The frames an ``[entry]`` state may be given in.
ENTRY_FRAMES = ("relative", "inertial")
#: The equations a closed-loop run flies (``[entry] model``).
ENTRY_MODELS = ("planar", "rotating")

_ENTRY = [
    Field("velocity", "velocity", 0.0, 2.0e4, required=False, default=25_000 * 0.3048,
          open_minimum=True, description="entry velocity V_E"),
    Field("flight_path_angle", "angle", -math.pi / 2, math.pi / 2, required=False,
          default=math.radians(-60.0), description="entry flight-path angle, negative down"),
    Field("altitude", "length", 0.0, 1.0e7, required=False, default=1.089e6 * 0.3048,
          open_minimum=True, description="entry altitude"),
    Field("gravity_model", "text", required=False, default="inverse_square",
          choices=("inverse_square", "constant", "none")),
    Field("frame", "text", required=False, default="relative", choices=ENTRY_FRAMES,
          description="the frame velocity, flight_path_angle and heading are given in "
                      "(inertial: converted to planet-relative with the planet's rotation)"),
    Field("latitude", "angle", -math.pi / 2, math.pi / 2, required=False, default=None,
          description="planetocentric latitude at entry (needed with frame = inertial)"),
    Field("longitude", "angle", -2 * math.pi, 2 * math.pi, required=False, default=None,
          description="body-fixed longitude at entry, east positive (recorded)"),
    Field("heading", "angle", -2 * math.pi, 2 * math.pi, required=False, default=None,
          description="azimuth of the velocity, clockwise from north (needed with "
                      "frame = inertial)"),
    Field("model", "text", required=False, default="planar", choices=ENTRY_MODELS,
          description="the equations flown: planar (one plane over a sphere at rest) or "
                      "rotating (the planet-relative equations over the rotating planet with "
                      "its J2; needs latitude and heading; chute run and campaigns)"),
]
_PLANT = [
    Field("density_scale", "dimensionless", 0.0, 10.0, required=False, default=1.0,
          open_minimum=True, description="multiplies the atmosphere's density"),
    Field("lift_to_drag", "dimensionless", -2.0, 2.0, required=False, default=None,
          description="override the vehicle's L/D"),
]
_SITE = [
    Field("elevation", "length", -1.0e4, 3.0e4, required=False, default=0.0,
          description="the ground at the landing site above the atmosphere's datum (for "
                      "Mars-GRAM, the areoid): the run ends there, and the [qualification] "
                      "altitude floor and the reported above-ground altitudes are measured "
                      "from it"),
]
_RUN = [
    Field("rk4_substeps", "dimensionless", 1, 100, required=False, default=1, integer=True,
          description="RK4 steps per sample tick"),
    Field("max_time", "time", 0.0, 1.0e5, required=False, default=600.0, open_minimum=True),
    Field("stop_after_deploy", "time", 0.0, 1.0e5, required=False, default=20.0,
          description="keep flying this long after the deploy command"),
    Field("stop_altitude", "length", 0.0, 1.0e6, required=False, default=0.0),
    Field("frame_drop_every", "dimensionless", 0, 1_000_000, required=False, default=0,
          integer=True,
          description="drop one input frame in every N (0: none)"),
    Field("sample_jitter_fraction", "dimensionless", 0.0, 0.5, required=False, default=0.0,
          description="sample instant jitter, uniform +- this fraction of a period"),
]
_IMU = [
    Field("bias", "acceleration", -1.0e3, 1.0e3, required=False, default=0.0),
    Field("scale_factor_error", "dimensionless", -0.9, 10.0, required=False, default=0.0),
    Field("misalignment", "angle", -math.pi / 4, math.pi / 4, required=False, default=0.0),
    Field("noise_density", "noise_density", 0.0, 100.0, required=False, default=0.0),
    Field("noise_peak_fraction", "dimensionless", 0.0, 1.0, required=False, default=None,
          description="white noise sigma per sample as a fraction of the true peak"),
    Field("quantization", "acceleration", 0.0, 100.0, required=False, default=0.0),
    Field("full_scale", "acceleration", 0.0, 1.0e5, required=False, default=2000.0,
          open_minimum=True),
]
_AOA = [
    Field("amplitude", "angle", 0.0, math.pi / 2, required=False, default=0.0),
    Field("frequency", "frequency", 0.0, 100.0, required=False, default=0.0),
    Field("phase", "angle", -2 * math.pi, 2 * math.pi, required=False, default=0.0),
    Field("reference_dynamic_pressure", "pressure", 0.0, 1.0e7, required=False, default=0.0,
          description="q at which the amplitude is given (0: constant amplitude)"),
    Field("q_exponent", "dimensionless", 0.0, 2.0, required=False, default=0.25),
    Field("max_amplitude", "angle", 0.0, math.pi / 2, required=False,
          default=math.radians(45.0)),
    Field("law", "text", required=False, default="axial_force",
          choices=AOA_LAWS),
    Field("axial_drop_at_reference", "dimensionless", 0.0, 0.5, required=False, default=0.04),
    Field("reference_angle", "angle", 0.0, math.pi / 2, required=False,
          default=math.radians(20.0), open_minimum=True),
    Field("sensor_bandwidth", "frequency", 0.0, 1.0e4, required=False, default=0.0,
          description="damped accelerometer: first-order bandwidth (0: ideal)"),
]
_PARACHUTE = [
    Field("mass", "mass", 0.0, 1.0e6, required=False, default=600.0, open_minimum=True),
    Field("canopy_cd_area", "area", 0.0, 1.0e4, required=False, default=100.0),
    Field("inflation_delay", "time", 0.0, 100.0, required=False, default=0.5),
    Field("inflation_time", "time", 0.0, 100.0, required=False, default=1.0),
]
_QUAL = [
    Field("max_dynamic_pressure", "pressure", 0.0, 1.0e7, required=False, default=6500.0,
          open_minimum=True),
    Field("max_mach", "dimensionless", 0.0, 100.0, required=False, default=4.5,
          open_minimum=True),
    Field("max_heating_ratio", "dimensionless", 0.0, 100.0, required=False, default=1.0,
          open_minimum=True, description="Eq 4 heating over the Hyperflo point"),
    Field("heating_exponent", "dimensionless", 3.0, 3.5, required=False, default=3.5),
    Field("min_altitude", "length", 0.0, 1.0e6, required=False, default=5000.0,
          description="the deploy's altitude floor above the ground at the site ([site] "
                      "elevation; without one, above the datum)"),
    Field("min_dynamic_pressure", "pressure", 0.0, 1.0e7, required=False,
          default=MIN_DYNAMIC_PRESSURE_PA,
          description="the canopy cannot inflate below this (a deploy in near vacuum fails)"),
]
_COMMAND = [
    Field("time", "time", 0.0, 1.0e5),
    Field("command", "text", choices=tuple(c.name.lower() for c in CommandId)),
]
_FAULT = [
    Field("kind", "text", choices=tuple(FAULT_KINDS)),
    Field("channels", "text", required=False, default=None),  # checked below
    Field("start", "time", -1.0e5, 1.0e5),
    Field("duration", "time", 0.0, 1.0e6, required=False, default=1.0e6, open_minimum=True),
    Field("time_reference", "text", required=False, default="entry",
          choices=("entry", "peak")),
    Field("value", "acceleration", -1.0e5, 1.0e5, required=False, default=None),
    Field("value_peak_fraction", "dimensionless", -10.0, 10.0, required=False, default=None),
]


@dataclass(frozen=True)
class Parachute:
    """Canopy: opens ``inflation_delay_s`` after the command, full after ``inflation_time_s``."""

    mass_kg: float
    canopy_cd_area_m2: float
    inflation_delay_s: float
    inflation_time_s: float


@dataclass(frozen=True)
class Qualification:
    """The parachute's qualification box (deploy limits).

    Every altitude the simulator flies and reports is above the atmosphere's datum, so
    the floor is held that way too: ``min_altitude_m`` is the ``[qualification]``
    floor (given above the ground at the site) plus the site's elevation, and every
    check compares like with like. ``min_altitude_above_ground_m`` is the floor as given.
    """

    max_dynamic_pressure_pa: float
    max_mach: float
    max_heating_ratio: float
    heating_exponent: float
    #: the altitude floor above the datum, m (the given floor plus the site elevation)
    min_altitude_m: float
    #: the least dynamic pressure the canopy inflates in, Pa (:data:`MIN_DYNAMIC_PRESSURE_PA`)
    min_dynamic_pressure_pa: float = 0.0
    #: the site's ground above the datum, m (``[site] elevation``)
    site_elevation_m: float = 0.0

    @property
    def min_altitude_above_ground_m(self) -> float:
        """The altitude floor as the ``[qualification]`` table gives it, m above ground."""
        return self.min_altitude_m - self.site_elevation_m

    @property
    def limits(self) -> tuple[Limit, ...]:
        """The box's limits (:data:`QUALIFICATION_TABLE`)."""
        return QUALIFICATION_TABLE

    def limit_value(self, limit: Limit) -> float:
        """This box's value of ``limit``."""
        return float(getattr(self, limit.field))


@dataclass(frozen=True)
class Limit:
    """One limit of the qualification box: what it tests, how, and every name it goes by.

    :data:`QUALIFICATION_TABLE` holds the box's limits; the run's verdicts, the campaign's
    verdict columns and failure reasons, the summaries' violation counts, the design's
    margins, the preflight check and the plots all iterate it, so a limit added there is
    applied everywhere.

    Attributes
    ----------
    field : str
        Its :class:`Qualification` attribute (the summaries' ``violations`` key).
    quantity : str
        The deploy value it tests (a results column ``deploy_<quantity>``; the design's
        deploy-state column).
    direction : str
        ``"max"`` (a ceiling: value <= limit passes) or ``"min"`` (a floor: >=).
    name : str
        The verdict's and the design margin's name.
    verdict_column : str
        The campaign results' boolean column.
    unit : str
        The limit's unit ("" for a ratio).
    label : str
        What a plot calls it.
    per_heating_exponent : bool
        The verdict is named for the box's heating exponent (``heating_ratio_n3``).
    """

    field: str
    quantity: str
    direction: str
    name: str
    verdict_column: str
    unit: str
    label: str
    per_heating_exponent: bool = False

    @property
    def op(self) -> str:
        """The comparison that passes: ``"<="`` for a ceiling, ``">="`` for a floor."""
        return "<=" if self.direction == "max" else ">="

    def verdict_name(self, heating_exponent: float) -> str:
        """The verdict's name in a run's report (``heating_ratio_n3.5`` for heating)."""
        return f"{self.name}_n{heating_exponent:g}" if self.per_heating_exponent else self.name

    def failure_reason(self, heating_exponent: float) -> str:
        """A failed run's ``failure_reason`` when this is its first failing limit."""
        return "violates_" + self.verdict_name(heating_exponent)

    def passes(self, value: Any, limit: Any) -> Any:
        """``value op limit`` for scalars or numpy arrays (NaN never passes)."""
        return value <= limit if self.direction == "max" else value >= limit

    def margin(self, value: float, limit: float) -> float:
        """The normalised margin of ``value`` to ``limit``: the fraction of the limit left
        (a ceiling: (limit - value) / limit; a floor: (value - limit) / limit, infinite
        for a floor of 0), negative beyond it."""
        if self.direction == "min" and limit <= 0.0:
            return math.inf  # a floor of 0 (none) is met by any deploy
        room = limit - value if self.direction == "max" else value - limit
        return room / limit


#: The qualification box, limit by limit (order: the verdicts', the results' columns',
#: the first failing limit's). The last is the floor a canopy inflates in: without it a
#: deploy in vacuum (q ~ 1e-11 Pa) would pass every ceiling.
QUALIFICATION_TABLE = (
    Limit("max_dynamic_pressure_pa", "dynamic_pressure_pa", "max", "dynamic_pressure_pa",
          "verdict_dynamic_pressure", "Pa", "q limit"),
    Limit("max_mach", "mach", "max", "mach", "verdict_mach", "", "Mach limit"),
    Limit("max_heating_ratio", "heating_ratio", "max", "heating_ratio", "verdict_heating", "",
          "heating limit", per_heating_exponent=True),
    Limit("min_altitude_m", "altitude_m", "min", "altitude_m", "verdict_altitude", "m",
          "altitude floor"),
    Limit("min_dynamic_pressure_pa", "dynamic_pressure_pa", "min", "min_dynamic_pressure_pa",
          "verdict_min_dynamic_pressure", "Pa", "inflation floor"),
)


@dataclass(frozen=True)
class FaultSpec:
    """A fault as written in a scenario (times may be relative to T_pk)."""

    kind: str
    channels: tuple[int, ...]
    start_s: float
    duration_s: float
    time_reference: str
    value_mps2: float | None
    value_peak_fraction: float | None


@dataclass(frozen=True)
class EntryFrame:
    """The ``[entry]`` state as the scenario gives it, before any conversion.

    The 3-DOF flies the planet-relative state (``Scenario.case``): with
    ``frame = "inertial"`` the given speed and angle are converted with the
    planet's rotation at the given latitude and heading
    (:func:`sim.physics.frames.inertial_to_relative`).

    Attributes
    ----------
    frame : str
        ``"relative"`` or ``"inertial"``.
    velocity_mps, flight_path_angle_rad : float
        As given, in ``frame``.
    latitude_rad, longitude_rad, heading_rad : float or None
        As given (None: not given).
    model : str
        ``"planar"`` or ``"rotating"``: the equations the run flies.
    """

    frame: str = "relative"
    velocity_mps: float = math.nan
    flight_path_angle_rad: float = math.nan
    latitude_rad: float | None = None
    longitude_rad: float | None = None
    heading_rad: float | None = None
    model: str = "planar"


def entry_frame_problems(frame: EntryFrame, planet: Planet) -> list[str]:
    """What keeps ``frame`` from being converted over ``planet``, or flown by its model
    (empty: nothing)."""
    problems = [f"model = \"rotating\" needs {key} (the equations fly a position and a "
                "direction on the planet)" for key, value in (
                    ("latitude_deg", frame.latitude_rad), ("heading_deg", frame.heading_rad))
                if frame.model == "rotating" and value is None]
    if frame.frame != "inertial":
        return problems
    problems += [f"frame = \"inertial\" needs {key} (the rotation's effect depends on it)"
                 for key, value in (("latitude_deg", frame.latitude_rad),
                                    ("heading_deg", frame.heading_rad)) if value is None]
    if planet.rotation_rate_rad_s == 0.0:
        problems.append(
            f"frame = \"inertial\" over planet '{planet.name}', which does not rotate (no "
            "rotation_rate in its file): the inertial and relative states would be the "
            "same; give frame = \"relative\", or an atmosphere over a rotating planet "
            "(configs/planets/mars_mean.toml)")
    return problems


def planar_only_problem(scenario: Scenario, what: str) -> str:
    """Why ``what`` cannot fly ``scenario`` (empty: it can): ``chute run`` and campaigns
    (the compiled kernel) fly ``[entry] model = "rotating"``; the rest fly the planar
    model and must not fly a rotating scenario as a planar one without saying so."""
    if scenario.entry.model != "rotating":
        return ""
    return (f"{what} flies the planar model; [entry] model = \"rotating\" is flown by "
            "chute run and chute campaign only so far (set entry.model=planar to fly it "
            "planar)")


def relative_entry(frame: EntryFrame, planet: Planet, altitude_m: float) -> EntryState:
    """The planet-relative entry state the 3-DOF flies, from the state as given.

    Parameters
    ----------
    frame : EntryFrame
        The given state (:func:`entry_frame_problems` must be empty).
    planet : Planet
        Its radius (r = R + h) and rotation rate.
    altitude_m : float
        Entry altitude above the sphere, m.

    Returns
    -------
    EntryState
        Relative speed, flight-path angle and heading; a missing latitude, longitude
        or heading is 0 in the state (none of them changes a relative state).
    """
    state = EntryState(radius_m=planet.radius_m + altitude_m,
                       latitude_rad=frame.latitude_rad or 0.0,
                       longitude_rad=frame.longitude_rad or 0.0,
                       speed_mps=frame.velocity_mps,
                       flight_path_angle_rad=frame.flight_path_angle_rad,
                       heading_rad=frame.heading_rad or 0.0)
    if frame.frame == "inertial":
        return inertial_to_relative(state, planet.rotation_rate_rad_s)
    return state


def flown_case(given: EntryFrame, atmosphere: Atmosphere, vehicle: Vehicle, altitude_m: float,
               gravity_model: str = "inverse_square", flat_planet: bool = False,
               ground_altitude_m: float = 0.0) -> EntryCase:
    """The entry case the 3-DOF flies for an entry as given: the one place a given
    state becomes the flown one (a scenario file, :meth:`Scenario.with_entry` and each
    campaign run go through it).

    Raises
    ------
    ConfigError
        Every problem at once: the frame's (:func:`entry_frame_problems`), the state's
        (:func:`sim.physics.entry.entry_state_problems`), a state moving with the surface.
    """
    problems = entry_frame_problems(given, atmosphere.planet)
    if problems:
        raise ConfigError([*problems, *entry_state_problems(given.velocity_mps,
                                                             given.flight_path_angle_rad)])
    try:
        flown = relative_entry(given, atmosphere.planet, altitude_m)
    except ValueError as exc:  # a state that moves with the surface has no direction
        raise ConfigError([str(exc)]) from None
    return EntryCase(atmosphere=atmosphere, vehicle=vehicle, entry_velocity_mps=flown.speed_mps,
                     entry_flight_path_angle_rad=flown.flight_path_angle_rad,
                     entry_altitude_m=altitude_m, gravity_model=gravity_model,
                     flat_planet=flat_planet, ground_altitude_m=ground_altitude_m)


@dataclass(frozen=True)
class Scenario:
    """Everything one closed-loop run needs, validated."""

    name: str
    description: str
    case: EntryCase
    density_scale: float
    fsw_name: str
    fsw_values: dict[str, Any]
    fsw: Params
    imu_channels: tuple[ChannelModel, ...]
    noise_peak_fraction: tuple[float | None, ...]
    aoa: AoaModel
    faults: tuple[FaultSpec, ...]
    parachute: Parachute
    qualification: Qualification
    commands: tuple[tuple[float, CommandId], ...]
    seed: int
    run: int
    rk4_substeps: int
    max_time_s: float
    stop_after_deploy_s: float
    stop_altitude_m: float
    frame_drop_every: int
    sample_jitter_fraction: float
    #: a campaign's correlated density perturbation, drawn for (seed, run); None: none
    density_perturbation: DensityPerturbation | None = None
    #: the settings laid over the file (``--set``, ``--vehicle``, ...), as given
    overrides: tuple[str, ...] = ()
    #: the [entry] state as given (``case`` holds the planet-relative one it flies)
    entry: EntryFrame = EntryFrame()
    #: the wind profile: rows of (altitude m above the datum, east m/s, north m/s); none: ()
    wind: tuple[tuple[float, float, float], ...] = ()

    def with_overrides(self, **changes: Any) -> Scenario:
        """A copy with fields replaced (entry changes go through :meth:`with_entry`)."""
        return replace(self, **changes)

    def with_entry(self, atmosphere: str | None = None, entry_angle_deg: float | None = None,
                   entry_velocity_mps: float | None = None) -> Scenario:
        """A copy with another atmosphere, entry angle or entry velocity (validated;
        every problem named at once)."""
        c = self.case
        # velocity and angle are in the frame the scenario gives its entry in
        velocity = (entry_velocity_mps if entry_velocity_mps is not None
                    else self.entry.velocity_mps)
        angle = (math.radians(entry_angle_deg) if entry_angle_deg is not None
                 else self.entry.flight_path_angle_rad)
        given = replace(self.entry, velocity_mps=velocity, flight_path_angle_rad=angle)
        atm = c.atmosphere
        if atmosphere:
            try:
                atm = load_atmosphere(atmosphere)
            except ConfigError as exc:
                raise ConfigError([*exc.problems, *entry_state_problems(velocity, angle)]
                                  ) from None
        case = flown_case(given, atm, c.vehicle, c.entry_altitude_m, c.gravity_model,
                          c.flat_planet, c.ground_altitude_m)
        return replace(self, case=case, entry=given)


#: The scenario's tables (each a ``[section]`` of its file).
SECTIONS = ("entry", "site", "wind", "plant", "run", "imu", "aoa", "parachute", "qualification")
#: Top-level keys a ``--set`` may change (``base`` is the file's own business).
SETTABLE_TOP = ("atmosphere", "vehicle", "fsw", "seed", "description")


@dataclass(frozen=True)
class Overrides:
    """Settings laid over a scenario file (``--set KEY=VALUE``, ``--vehicle``, ...).

    Attributes
    ----------
    scenario : dict
        Partial scenario table (``{"qualification": {"max_mach": 2.0}}``), merged
        over the file key by key, a key in another unit replacing the file's.
    fsw : dict
        Flight-software parameter values laid over the parameter set, by name.
    text : tuple of str
        The settings as given (``"fsw.deploy_ratio=0.1"``), for the record.
    dispersions : dict
        A campaign's dispersion parameters, by dispersion key and parameter
        (``{"entry_flight_path_angle_deg": {"std": 0.2}}`` from
        ``dispersions.entry_flight_path_angle_deg.std=0.2``): only a campaign or a design
        reads them; a command that flies one scenario refuses them.
    """

    scenario: dict[str, Any]
    fsw: dict[str, Any]
    text: tuple[str, ...]
    dispersions: dict[str, dict[str, Any]] = field(default_factory=dict)


def setting_quantity(key: str) -> tuple[str, str]:
    """(section, quantity) a setting's key sets: its unit suffix dropped, so
    ``entry.altitude_km`` and ``entry.altitude_m`` are one quantity (``("entry",
    "altitude")``); ``fsw`` for a parameter, ``""`` for a top-level key."""
    section, _, name = key.rpartition(".")
    return section, name if section == "fsw" else _stem(name)


def parse_settings(settings: list[str] | tuple[str, ...], option: str = "--set",
                   given_as: list[str] | tuple[str, ...] | None = None) -> Overrides:
    """Settings ``KEY=VALUE`` as :class:`Overrides` (every malformed one named at once).

    ``KEY`` is a top-level scenario key (:data:`SETTABLE_TOP`), ``SECTION.KEY`` for a
    key of one of :data:`SECTIONS` (``qualification.max_mach``, ``entry.altitude_km``),
    ``fsw.NAME`` for a flight-software parameter, or ``dispersions.KEY.PARAM`` for a
    parameter of a campaign's dispersion (``dispersions.entry_velocity_mps.std``; checked
    when the campaign is read). ``VALUE`` is read as a TOML value
    (``0.1``, ``true``, ``"text"``, ``[1, 2]``); anything else is taken as text
    (``atmosphere=H``). Values are checked, with units and ranges, when the scenario is
    built, like the file's own.

    Two settings of one quantity (``entry.altitude_km`` and ``entry.altitude_m``, or one
    key twice) are a conflict, named with both as given (``given_as``: how each setting
    was typed, e.g. ``--entry-altitude-m 120000``; default ``--set ITEM``), never resolved
    by order.

    Raises
    ------
    ConfigError
        Naming every setting without ``=``, with an unknown section or key path, and
        every conflict.
    """
    import tomllib

    problems: list[str] = []
    scen: dict[str, Any] = {}
    fsw: dict[str, Any] = {}
    disp: dict[str, dict[str, Any]] = {}
    typed = list(given_as) if given_as is not None else [f"{option} {x}" for x in settings]
    seen: dict[tuple[str, str], str] = {}
    for item, as_typed in zip(settings, typed, strict=True):
        key, sep, text = item.partition("=")
        key = key.strip()
        if sep and key:
            quantity = setting_quantity(key)
            if quantity in seen:
                problems.append(f"{seen[quantity]} and {as_typed} both set "
                                f"{'.'.join(q for q in quantity if q)}; give one")
                continue
            seen[quantity] = as_typed
        if not sep or not key:
            problems.append(f"{option} {item!r}: expected KEY=VALUE (e.g. "
                            "fsw.deploy_ratio=0.10, qualification.max_mach=2.0)")
            continue
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        except ValueError:  # tomllib: an integer past Python's 4,300-digit limit
            problems.append(f"{option} {key}=...: the value is an integer of more than "
                            "4,300 digits; no key takes one")
            continue
        if isinstance(value, str) and not value:
            problems.append(f"{option} {item!r}: empty value")
            continue
        parts = key.split(".")
        if len(parts) == 1:
            if key not in SETTABLE_TOP:
                problems.append(f"{option} {item!r}: '{key}' is not a top-level scenario key; "
                                f"top-level: {', '.join(SETTABLE_TOP)}; or SECTION.KEY with "
                                f"SECTION one of {', '.join(SECTIONS)}, or fsw.PARAMETER")
                continue
            scen[key] = value
        elif len(parts) == 2 and parts[0] == "fsw":
            fsw[parts[1]] = value
        elif len(parts) == 2 and parts[0] in SECTIONS and parts[1] != "channels":
            scen.setdefault(parts[0], {})[parts[1]] = value
        elif len(parts) == 3 and parts[0] == "dispersions" and parts[1] and parts[2]:
            disp.setdefault(parts[1], {})[parts[2]] = value
        else:
            problems.append(f"{option} {item!r}: unknown key path '{key}'; give KEY, "
                            f"SECTION.KEY (SECTION one of {', '.join(SECTIONS)}), "
                            "fsw.PARAMETER or, for a campaign, dispersions.KEY.PARAMETER "
                            "(faults, commands and per-channel IMU tables are set in a "
                            "scenario file)")
    if problems:
        raise ConfigError(problems)
    return Overrides(scen, fsw, tuple(settings), disp)


def merge_overrides(a: Overrides, b: Overrides) -> Overrides:
    """``b`` laid over ``a``."""
    disp = {k: {**a.dispersions.get(k, {}), **b.dispersions.get(k, {})}
            for k in {**a.dispersions, **b.dispersions}}
    return Overrides(_merge(a.scenario, b.scenario), {**a.fsw, **b.fsw}, (*a.text, *b.text),
                     disp)


NO_OVERRIDES = Overrides({}, {}, ())


def overlay(raw: dict[str, Any], overrides: Overrides) -> dict[str, Any]:
    """A scenario table with ``overrides.scenario`` merged over it (as ``base`` merges)."""
    return _merge(raw, overrides.scenario)


def available_scenarios() -> list[str]:
    """Names of the scenario files in ``configs/scenarios``."""
    return sorted(p.stem for p in configs_dir("scenarios").glob("*.toml"))


def scenario_path(name_or_path: str | Path) -> Path:
    """The file of a scenario given by name or path."""
    text = str(name_or_path)
    if text.endswith(".toml") or os.sep in text:
        p = Path(text)
        if not p.is_file():
            raise ConfigError(f"scenario file not found: {p}")
        return p
    p = configs_dir("scenarios") / f"{text}.toml"
    if not p.is_file():
        raise ConfigError(f"unknown scenario '{text}'; valid: "
                          + ", ".join(available_scenarios()))
    return p


_SUFFIXES = sorted({s for fam in UNIT_FAMILIES.values() for s in fam if s}, key=len,
                   reverse=True)


def _stem(key: str) -> str:
    """A key without its unit suffix (``velocity_fps`` -> ``velocity``)."""
    for suffix in _SUFFIXES:
        if key.endswith("_" + suffix):
            return key[: -len(suffix) - 1]
    return key


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            # the same quantity in another unit replaces the base's spelling
            for old in [b for b in out if b != k and _stem(b) == _stem(k)
                        and not isinstance(out[b], dict)]:
                del out[old]
            out[k] = v
    return out


#: Top-level scenario keys that name a file (or a registry entry): a path written in a
#: scenario file is relative to that file.
FILE_KEYS = ("base", "vehicle", "atmosphere", "fsw")


def read_scenario_table(name_or_path: str | Path, _seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """The scenario's TOML with its ``base`` chain merged in; paths in each file
    (``vehicle``, ``atmosphere``, ``fsw``, ``base``) resolved against that file's
    directory."""
    path = scenario_path(name_or_path)
    key = str(path.resolve())
    if key in _seen:
        raise ConfigError(f"scenario '{path.stem}': base chain loops back to itself")
    raw = load_toml(path)
    for k in FILE_KEYS:
        if k in raw:
            raw[k] = relative_to_file(raw[k], path)
    base = raw.get("base")
    if isinstance(base, str) and base:
        raw = _merge(read_scenario_table(base, (*_seen, key)), raw)
    raw["base"] = base if isinstance(base, str) else raw.get("base", "")
    return raw


def load_scenario(name_or_path: str | Path, extra_faults: list[dict[str, Any]] | None = None,
                  fsw: str | Path | None = None, overrides: Overrides = NO_OVERRIDES
                  ) -> Scenario:
    """Load and validate a scenario.

    Parameters
    ----------
    name_or_path : str or Path
        Registry name (``configs/scenarios/NAME.toml``) or a TOML path.
    extra_faults : list of dict, optional
        Fault tables appended to the scenario's own (``chute run --fault``).
    fsw : str or Path, optional
        A flight-software parameter file (``configs/fsw`` format) or name flown
        instead of the scenario's own ``fsw`` (``--fsw``).
    overrides : Overrides, optional
        Settings laid over the file (:func:`parse_settings`), checked as the file is.

    Raises
    ------
    ConfigError
        Every problem in the file: unknown keys, units, ranges, bad fault or
        command entries, and the FSW parameter set's problems.
    """
    path = scenario_path(name_or_path)
    raw = read_scenario_table(path)
    if extra_faults:
        raw = dict(raw)
        raw["faults"] = list(raw.get("faults", [])) + list(extra_faults)
    if fsw is not None:
        raw = {**raw, "fsw": str(fsw)}
    if overrides.dispersions:
        raise ConfigError([f"--set dispersions.{k}.{p}: a campaign's dispersion; this command "
                           "flies one scenario (give it to chute campaign or fsw design "
                           "--mission)" for k, ps in overrides.dispersions.items() for p in ps])
    raw = overlay(raw, overrides)
    given = " with " + " ".join(overrides.text) if overrides.text else ""
    return scenario_from_table(raw, path.stem, f"scenario '{path.stem}' ({path}){given}",
                               overrides)


def _table(raw: dict[str, Any], key: str, context: str, problems: list[str]) -> dict[str, Any]:
    value = raw.get(key, {})
    if not isinstance(value, dict):
        problems.append(f"{context}: [{key}] must be a table")
        return {}
    return value


def _list(raw: dict[str, Any], key: str, context: str, problems: list[str]
          ) -> list[dict[str, Any]]:
    value = raw.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        problems.append(f"{context}: '{key}' must be an array of tables ([[{key}]])")
        return []
    return value


def scenario_from_table(raw: dict[str, Any], name: str, context: str,
                        overrides: Overrides = NO_OVERRIDES) -> Scenario:
    """Build a :class:`Scenario` from a merged TOML table (see :func:`load_scenario`);
    ``overrides.fsw`` is laid over the parameter set and ``overrides.text`` recorded
    (the scenario part is already in ``raw``). Each part is read by its own stage, in
    the file's order, naming its problems; one refusal names them all."""
    problems: list[str] = []
    sections = SECTIONS
    top = parse_table(raw, _TOP, context, problems,
                      ignore=(*sections, "commands", "faults"))
    tables = {s: _table(raw, s, context, problems) for s in sections}
    entry = parse_table(tables["entry"], _ENTRY, f"{context} [entry]", problems)
    site = parse_table(tables["site"], _SITE, f"{context} [site]", problems)
    wind = wind_profile(tables["wind"], f"{context} [wind]", problems)
    plant = parse_table(tables["plant"], _PLANT, f"{context} [plant]", problems)
    run = parse_table(tables["run"], _RUN, f"{context} [run]", problems)
    imu_raw = dict(tables["imu"])
    channel_tables = imu_raw.pop("channels", [])
    imu = parse_table(imu_raw, _IMU, f"{context} [imu]", problems)
    aoa = parse_table(tables["aoa"], _AOA, f"{context} [aoa]", problems)
    chute = parse_table(tables["parachute"], _PARACHUTE, f"{context} [parachute]", problems)
    qual = parse_table(tables["qualification"], _QUAL, f"{context} [qualification]", problems)
    _check_box(qual, entry, site, f"{context} [qualification]", problems)
    fsw_values, fsw_params = _read_fsw(top, overrides, context, problems)
    n_channels = fsw_params.n_channels if fsw_params else 3
    channels, noise_fraction = _read_channels(imu, channel_tables, n_channels, context,
                                              problems)
    commands = _read_commands(raw, context, problems)
    faults = _read_faults(raw, n_channels, context, problems)
    atm, vehicle = _read_models(top, plant, problems)
    given = _read_entry_frame(entry, faults, noise_fraction, context, problems)
    case = None
    if atm is not None and vehicle is not None and len(entry) == len(_ENTRY):
        try:
            case = flown_case(given, atm, vehicle, entry["altitude"], entry["gravity_model"],
                              ground_altitude_m=site.get("elevation", 0.0))
        except ConfigError as exc:
            problems.extend(f"{context} [entry]: {p}" for p in exc.problems)
    # whole-number fields (Field.integer) arrive checked and exact, or None when refused
    seed = int(top.get("seed") or 0)
    run_index = int(top.get("run") or 0)
    substeps = int(run.get("rk4_substeps") or 0)
    drop = int(run.get("frame_drop_every") or 0)
    if drop == 1:
        problems.append(f"{context} [run]: 'frame_drop_every' = 1 would drop every frame")
    force_table = _force_table(aoa, case, context, problems)
    if wind and case is not None:
        problems.extend(wind_problems(wind, case, given.model, f"{context} [wind]"))
    if problems or case is None or fsw_params is None:
        raise ConfigError(problems)
    return Scenario(
        name=name, description=top["description"], case=case,
        density_scale=plant["density_scale"], fsw_name=str(top["fsw"]),
        fsw_values=fsw_values, fsw=fsw_params, imu_channels=tuple(channels),
        noise_peak_fraction=tuple(noise_fraction),
        aoa=AoaModel(
            amplitude_rad=aoa["amplitude"], frequency_hz=aoa["frequency"],
            phase_rad=aoa["phase"], reference_dynamic_pressure_pa=aoa[
                "reference_dynamic_pressure"], q_exponent=aoa["q_exponent"],
            max_amplitude_rad=aoa["max_amplitude"], law=aoa["law"],
            axial_drop_at_reference=aoa["axial_drop_at_reference"],
            reference_angle_rad=aoa["reference_angle"],
            sensor_bandwidth_hz=aoa["sensor_bandwidth"], force_table=force_table),
        faults=tuple(faults),
        parachute=Parachute(chute["mass"], chute["canopy_cd_area"], chute["inflation_delay"],
                            chute["inflation_time"]),
        qualification=Qualification(qual["max_dynamic_pressure"], qual["max_mach"],
                                    qual["max_heating_ratio"], qual["heating_exponent"],
                                    qual["min_altitude"] + site["elevation"],
                                    qual["min_dynamic_pressure"],
                                    site_elevation_m=site["elevation"]),
        commands=tuple(sorted(commands, key=lambda c: c[0])), seed=seed, run=run_index,
        rk4_substeps=substeps, max_time_s=run["max_time"],
        stop_after_deploy_s=run["stop_after_deploy"], stop_altitude_m=run["stop_altitude"],
        frame_drop_every=drop, sample_jitter_fraction=run["sample_jitter_fraction"],
        overrides=overrides.text, entry=given, wind=wind,
    )


def _read_fsw(top: dict[str, Any], overrides: Overrides, context: str,
              problems: list[str]) -> tuple[dict[str, Any], Any]:
    """The flight-software parameter set (``fsw``, with ``--fsw``/``--set fsw.*`` laid
    over it): its values and its :class:`flightsw.parameters.Params` (None if refused)."""
    fsw_params = None
    fsw_values: dict[str, Any] = {}
    try:
        fsw_values = {**load_fsw_values(top.get("fsw") or "default"), **overrides.fsw}
        fsw_params = check_fsw_values(fsw_values, f"{context} fsw '{top.get('fsw')}'")
    except ConfigError as exc:
        problems.extend(exc.problems)
    return fsw_values, fsw_params


def _read_channels(imu: dict[str, Any], channel_tables: Any, n_channels: int, context: str,
                   problems: list[str]) -> tuple[list[ChannelModel], list[float | None]]:
    """Each channel's sensor model (its ``[[imu.channels]]`` keys over ``[imu]``'s) and
    its noise as a fraction of the peak (None: a density); none built once a problem
    has been named."""
    if not isinstance(channel_tables, list) or not all(
            isinstance(t, dict) for t in channel_tables):
        problems.append(f"{context} [imu]: 'channels' must be an array of tables "
                        "([[imu.channels]])")
        channel_tables = []
    if len(channel_tables) > n_channels:
        problems.append(f"{context} [imu]: {len(channel_tables)} [[imu.channels]] entries for "
                        f"{n_channels} channels in use")
    channels: list[ChannelModel] = []
    noise_fraction: list[float | None] = []
    channel_fields = [replace(f, default=None) for f in _IMU]
    for c in range(n_channels):
        own = channel_tables[c] if c < len(channel_tables) else {}
        mine = parse_table(own, channel_fields, f"{context} [[imu.channels]] #{c}", problems)
        # a channel's own keys win; the rest come from [imu]
        v = {f.name: mine[f.name] if mine.get(f.name) is not None else imu.get(f.name)
             for f in _IMU}
        if problems:
            continue
        channels.append(ChannelModel(
            bias_mps2=v["bias"], scale_factor_error=v["scale_factor_error"],
            misalignment_rad=v["misalignment"], noise_density_mps2_rthz=v["noise_density"],
            quantization_mps2=v["quantization"], full_scale_mps2=v["full_scale"]))
        noise_fraction.append(v["noise_peak_fraction"])
    return channels, noise_fraction


def _read_commands(raw: dict[str, Any], context: str,
                   problems: list[str]) -> list[tuple[float, CommandId]]:
    """``[[commands]]`` (time s, command); an arm at 1 s when none are given."""
    commands: list[tuple[float, CommandId]] = []
    cmd_tables = _list(raw, "commands", context, problems) if "commands" in raw else [
        {"time_s": 1.0, "command": "arm"}]
    for i, t in enumerate(cmd_tables):
        v = parse_table(t, _COMMAND, f"{context} [[commands]] #{i}", problems)
        if "time" in v and "command" in v:
            commands.append((v["time"], CommandId[v["command"].upper()]))
    return commands


def _read_faults(raw: dict[str, Any], n_channels: int, context: str,
                 problems: list[str]) -> list[FaultSpec]:
    """``[[faults]]``: each fault's kind, channels, timing and value."""
    faults: list[FaultSpec] = []
    for i, t in enumerate(_list(raw, "faults", context, problems)):
        ctx = f"{context} [[faults]] #{i}"
        t = dict(t)
        chans = t.pop("channels", "all")
        v = parse_table(t, [f for f in _FAULT if f.name != "channels"], ctx, problems)
        if chans == "all":
            chan_tuple = tuple(range(n_channels))
        elif (isinstance(chans, list) and chans and all(
                isinstance(c, int) and not isinstance(c, bool) for c in chans)):
            bad = [c for c in chans if not 0 <= c < n_channels]
            if bad:
                problems.append(f"{ctx}: 'channels' = {chans!r}: channel(s) {bad} not in "
                                f"0..{n_channels - 1}")
            chan_tuple = tuple(chans)
        else:
            problems.append(f"{ctx}: 'channels' must be \"all\" or a list of channel numbers, "
                            f"got {chans!r}")
            chan_tuple = ()
        if "kind" not in v or "start" not in v:
            continue
        value, frac = v.get("value"), v.get("value_peak_fraction")
        needs = v["kind"] in ("spike", "bias_step", "saturation_burst")
        if needs and (value is None) == (frac is None):
            problems.append(f"{ctx}: kind '{v['kind']}' needs exactly one of 'value_mps2' or "
                            "'value_peak_fraction'")
        if not needs and (value is not None or frac is not None):
            problems.append(f"{ctx}: kind '{v['kind']}' takes no value")
        faults.append(FaultSpec(v["kind"], chan_tuple, v["start"], v["duration"],
                                v["time_reference"], value, frac))
    return faults


def _read_models(top: dict[str, Any], plant: dict[str, Any],
                 problems: list[str]) -> tuple[Any, Vehicle | None]:
    """The atmosphere and the vehicle (its lift-to-drag from ``[plant]`` when given)."""
    vehicle: Vehicle | None = None
    atm = None
    try:
        atm = load_atmosphere(top.get("atmosphere") or "J")
    except ConfigError as exc:
        problems.extend(exc.problems)
    try:
        vehicle = load_vehicle(top.get("vehicle") or "paper_capsule")
        if plant.get("lift_to_drag") is not None:
            vehicle = replace(vehicle, lift_to_drag=plant["lift_to_drag"])
    except ConfigError as exc:
        problems.extend(exc.problems)
    return atm, vehicle


def _read_entry_frame(entry: dict[str, Any], faults: list[FaultSpec],
                      noise_fraction: list[float | None], context: str,
                      problems: list[str]) -> EntryFrame:
    """The entry state as given (its frame and model); a rotating model is refused with
    the planar model's gravity or with faults and noise scaled from the planar peak."""
    given = EntryFrame()
    if len(entry) == len(_ENTRY):
        given = EntryFrame(frame=entry["frame"], velocity_mps=entry["velocity"],
                           flight_path_angle_rad=entry["flight_path_angle"],
                           latitude_rad=entry["latitude"], longitude_rad=entry["longitude"],
                           heading_rad=entry["heading"], model=entry["model"])
        if entry["model"] == "rotating" and entry["gravity_model"] != "inverse_square":
            problems.append(f"{context} [entry]: model = \"rotating\" flies the planet's own "
                            f"gravity (GM / r^2 with its J2); gravity_model = "
                            f"\"{entry['gravity_model']}\" is for the planar model")
        peak_timed = [f"fault {i + 1}" for i, f in enumerate(faults)
                      if f.time_reference == "peak" or f.value_peak_fraction is not None]
        peak_timed += [f"channel {c + 1}'s noise_peak_fraction"
                       for c, x in enumerate(noise_fraction) if x is not None]
        if entry["model"] == "rotating" and peak_timed:
            # the reference peak is a planar integration: over the rotating planet the
            # peak comes seconds earlier, so a fault "at T_pk" would miss it unsaid
            verb = "is" if len(peak_timed) == 1 else "are"
            problems.append(f"{context}: {', '.join(peak_timed)} {verb} timed or scaled from "
                            "the true peak, which is computed on the planar model; model = "
                            "\"rotating\" takes faults timed from the entry and noise as a "
                            "density")
    return given


def _force_table(aoa: dict[str, Any], case: Any, context: str,
                 problems: list[str]) -> tuple[float, ...]:
    """The vehicle's force-direction table for ``law = "force_direction"`` (empty
    otherwise)."""
    force_table: tuple[float, ...] = ()
    if aoa.get("law") == "force_direction" and case is not None:
        if case.vehicle.force_direction is None:
            problems.append(f"{context} [aoa]: law = \"force_direction\" needs a vehicle "
                            f"with aerodynamics; '{case.vehicle.name}' declares none (give it "
                            "aero_model = \"sphere_cone\" or \"table\")")
        else:
            force_table = case.vehicle.force_direction
    return force_table


#: The keys of ``[wind]``: the profile, altitudes in km or m
WIND_KEYS = {"table_km": 1000.0, "table_m": 1.0}


def wind_profile(raw: dict[str, Any], context: str, problems: list[str]
                 ) -> tuple[tuple[float, float, float], ...]:
    """``[wind] table_km = [[altitude, east m/s, north m/s], ...]`` (or ``table_m``) as
    rows in metres, every problem appended: a row not three finite numbers, altitudes
    not increasing."""
    unknown = sorted(set(raw) - set(WIND_KEYS))
    if unknown:
        problems.append(f"{context}: unknown key(s) {', '.join(unknown)}; [wind] takes one of "
                        + ", ".join(WIND_KEYS) + " = [[altitude, east_mps, north_mps], ...]")
    given = [k for k in WIND_KEYS if k in raw]
    if len(given) > 1:
        problems.append(f"{context}: give one of {', '.join(given)}")
    if len(given) != 1:
        return ()
    key = given[0]
    table = raw[key]
    if not isinstance(table, list) or len(table) < 2:
        problems.append(f"{context}: {key} must be a list of at least two "
                        "[altitude, east_mps, north_mps] rows")
        return ()
    rows: list[tuple[float, float, float]] = []
    n_before = len(problems)
    for i, row in enumerate(table):
        ok = (isinstance(row, list) and len(row) == 3
              and all(isinstance(x, int | float) and not isinstance(x, bool)
                      and math.isfinite(x) for x in row))
        if not ok:
            problems.append(f"{context}: {key} row {i + 1} = {row!r} is not three finite "
                            "numbers [altitude, east_mps, north_mps]")
            continue
        rows.append((float(row[0]) * WIND_KEYS[key], float(row[1]), float(row[2])))
    if len(problems) == n_before:
        bad = [i + 2 for i in range(len(rows) - 1) if not rows[i + 1][0] > rows[i][0]]
        if bad:
            problems.append(f"{context}: {key} altitudes must be strictly increasing (rows "
                            f"{', '.join(map(str, bad))})")
    return tuple(rows) if len(problems) == n_before else ()


def wind_problems(wind: tuple[tuple[float, float, float], ...], case: EntryCase, model: str,
                  context: str) -> list[str]:
    """What keeps a wind profile from being flown: the planar model (it has no east or
    north), a lifting vehicle (its lift with a wind is not modelled), a profile that
    does not cover the flight (nothing is extrapolated)."""
    out = []
    if model != "rotating":
        out.append(f"{context}: a wind needs [entry] model = \"rotating\" (the planar model "
                   "has no east or north to blow along)")
    if case.vehicle.lift_to_drag != 0.0:
        out.append(f"{context}: vehicle '{case.vehicle.name}' has lift (L/D = "
                   f"{case.vehicle.lift_to_drag:g}); lift in a wind is not modelled, only drag")
    low, high = case.floor_altitude_m, case.entry_altitude_m
    if wind[0][0] > low or wind[-1][0] < high:
        out.append(f"{context}: the profile spans {wind[0][0]:.6g} .. {wind[-1][0]:.6g} m; the "
                   f"flight reaches {low:.6g} .. {high:.6g} m (the ground or the atmosphere's "
                   "bottom to the entry), and a wind is not extrapolated")
    return out


def _check_box(qual: dict[str, Any], entry: dict[str, Any], site: dict[str, Any],
               context: str, problems: list[str]) -> None:
    """A box no deploy can be inside is bad input, not a run that fails: the canopy's
    inflation floor at or above its ceiling, or the altitude floor (above the ground at
    the site) at or above the entry."""
    lo, hi = qual.get("min_dynamic_pressure"), qual.get("max_dynamic_pressure")
    if lo is not None and hi is not None and lo >= hi:
        problems.append(f"{context}: min_dynamic_pressure ({lo:.6g} Pa) is at or above "
                        f"max_dynamic_pressure ({hi:.6g} Pa): no deploy can be inside the box")
    floor, h0, ground = qual.get("min_altitude"), entry.get("altitude"), site.get("elevation")
    if floor is not None and h0 is not None and ground is not None and floor + ground >= h0:
        where = f" + the site's elevation {ground:.6g} m" if ground else ""
        problems.append(f"{context}: min_altitude ({floor:.6g} m{where}) is at or above the "
                        f"entry altitude ({h0:.6g} m): no deploy can be inside the box")


def scenario_schema() -> dict[str, list[Field]]:
    """The keys of a scenario file by table (``""``: top level; ``imu.channels``, each
    ``[[imu.channels]]`` entry, takes the ``imu`` keys), for the configs reference."""
    return {"": _TOP, "entry": _ENTRY, "site": _SITE, "plant": _PLANT, "run": _RUN,
            "imu": _IMU, "aoa": _AOA, "parachute": _PARACHUTE, "qualification": _QUAL,
            "commands": _COMMAND,
            "faults": _FAULT}

"""JSBSim as a second plant: the only module that sees ft, slug and psf.

From the project's own planet, atmosphere and vehicle it writes, into a
temporary directory:

* a **planet file** (spherical, GM = g0 R^2; no rotation and J2 = 0 for the
  planar cross-check, the planet's own rotation rate and J2 for the rotating one) whose
  ``atmosphere/override/{density,pressure,temperature}`` are functions of
  altitude, tabulated from our atmosphere model every ``table_step_m``:
  ln rho and ln p interpolate linearly (exact for an isothermal layer), T
  linearly. Functions in the planet file run with the inertial model, after
  the state has been propagated and before the atmosphere and the
  aerodynamics, so JSBSim sees our air at its own current altitude with no
  lag. JSBSim's built-in Mars atmosphere is not used: it is fixed, and its
  speed of sound (gamma 1.4, air's R) is wrong for these models; for the same
  reason the Mach number of the C_D table is our own, ``aero/chute-mach`` =
  V / a(h) from a tabulated a(h);
* a **capsule** aircraft: reference area 1 ft^2, mass m/(C_D A) of that area
  (m/A with a C_D table), drag qbar (S C_D(Mach) + (C_D A)_canopy), lift
  (L/D) times the body drag, no moments.

The sensed specific force is the aerodynamic force over the mass of the
current frame (``forces/fwx-aero-lbs``, the wind-axis drag), not JSBSim's
accelerometer properties, which lag one frame. JSBSim's console output is
silenced (``JSBSIM_DEBUG=0`` before it is imported, debug level 0). One
FGFDMExec per process: its ``run()`` holds the interpreter lock, and a logger
set from a worker thread crashes it.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim.closedloop.eventlog import EVENT_COLUMNS
from sim.closedloop.flight import RunResult, prepare, result_from_outcome
from sim.closedloop.loop import (
    HISTORY_COLUMNS,
    FlightOptions,
    FlightOutcome,
    Plant,
    PreparedFlight,
    Track,
    specialise,
)
from sim.closedloop.onboard import ONBOARD, onboard_computer
from sim.closedloop.scenario import Scenario
from sim.config import ConfigError
from sim.physics.dynamics import (
    GRAVITY_INVERSE_SQUARE,
    AeroConditions,
    DynamicsParams,
    TrajectoryState,
    aero_conditions,
    cd_table,
)
from sim.units import FT_M, LBF_FT2_PA, SLUG_KG

REQUIRED_VERSION = "1.3.3"
_SLUG_FT3 = SLUG_KG / FT_M ** 3  # kg/m^3 per slug/ft^3
LBF_N = LBF_FT2_PA * FT_M * FT_M  # N per lbf
_G_FT = 32.174049  # lbm -> slug: JSBSim reads <emptywt> in lbs at standard gravity


class JsbsimError(ConfigError):
    """JSBSim is missing, the wrong version, or cannot represent a config (exit 2)."""


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Send file descriptor 1 to /dev/null: JSBSim's C++ side prints some load-time
    notices whatever its debug level, and they would corrupt ``--json`` output."""
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        yield
    finally:
        # the C++ side writes through C stdio: flush it before fd 1 comes back
        with contextlib.suppress(OSError, AttributeError):
            import ctypes

            ctypes.CDLL(None).fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


def require_jsbsim() -> Any:
    """The ``jsbsim`` module, silenced, after checking its version.

    Raises
    ------
    JsbsimError
        Not installed, or not version 1.3.3.
    """
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    try:
        import jsbsim
    except ImportError:
        raise JsbsimError(f"the JSBSim plant needs jsbsim=={REQUIRED_VERSION} "
                          f"(pip install jsbsim=={REQUIRED_VERSION}); it is not installed"
                          ) from None
    version = getattr(jsbsim, "__version__", "unknown")
    if version != REQUIRED_VERSION:
        raise JsbsimError(f"the JSBSim plant needs jsbsim=={REQUIRED_VERSION}; found {version}")
    return jsbsim


def check_representable(params: DynamicsParams, tables: np.ndarray) -> None:
    """Reject what this plant cannot represent, before anything runs."""
    problems = []
    if params.flat_planet:
        problems.append("the JSBSim plant flies a spherical planet: flat_planet is not "
                        "representable")
    if params.gravity_model != GRAVITY_INVERSE_SQUARE:
        problems.append("the JSBSim plant has inverse-square gravity only")
    cd_mach, cd_values = cd_table(params, tables)
    if cd_mach.size > 1 and float(cd_mach[0]) != 0.0:
        problems.append("the C_D table must start at Mach 0")
    if not np.all(np.isfinite(cd_values)) or np.any(cd_values <= 0):
        problems.append("C_D values must be finite and positive")
    if problems:
        raise JsbsimError(problems)


def _table(name: str, xs: list[float], ys: list[float], exp: bool, var: str) -> str:
    rows = "\n".join(f"{x!r} {y!r}" for x, y in zip(xs, ys, strict=True))
    body = (f'<table><independentVar lookup="row">{var}</independentVar>'
            f"<tableData>\n{rows}\n</tableData></table>")
    if exp:
        body = f"<exp>{body}</exp>"
    return f'<function name="{name}">{body}</function>'


def _adaptive_grid(row: Any, top_m: float, step_m: float, tol: float = 1e-9,
                   depth: int = 26) -> list[float]:
    """Altitudes at which linear interpolation of every quantity of ``row`` (ln rho, ln p,
    T, a) is within ``tol`` (relative) of the model at each interval's midpoint:
    an interval holding a layer boundary (a kink, e.g. the tropopause) is split down
    to about a micrometre, so JSBSim's table has the kink where the model has it."""
    out = [0.0]

    def ok(a: float, b: float, ya: tuple, yb: tuple) -> bool:
        m = 0.5 * (a + b)
        ym = row(m)
        return all(abs(0.5 * (u + v) - w) <= tol * max(1.0, abs(w))
                   for u, v, w in zip(ya, yb, ym, strict=True))

    def refine(a: float, b: float, ya: tuple, yb: tuple, level: int) -> None:
        if level >= depth or ok(a, b, ya, yb):
            out.append(b)
            return
        m = 0.5 * (a + b)
        ym = row(m)
        refine(a, m, ya, ym, level + 1)
        refine(m, b, ym, yb, level + 1)

    a = 0.0
    ya = row(a)
    while a < top_m:
        b = min(a + step_m, top_m)
        yb = row(b)
        refine(a, b, ya, yb, 0)
        a, ya = b, yb
    return out


def planet_xml(params: DynamicsParams, tables: np.ndarray, top_altitude_m: float,
               table_step_m: float = 25.0, rotation_rate_rad_s: float = 0.0, j2: float = 0.0
               ) -> str:
    """The planet file: sphere, GM, rotation and J2 (none by default), our atmosphere as
    override functions."""
    from sim.physics.atmosphere import atmosphere_state
    from sim.physics.dynamics import perturbation_at

    r_ft = params.planet_radius_m / FT_M
    gm_ft = params.surface_gravity_mps2 * params.planet_radius_m ** 2 / FT_M ** 3
    def density(h: float) -> float:
        rho = atmosphere_state(params.atmosphere, tables, h)[0] * params.density_scale
        if params.perturbation_rows > 0:
            rho *= 1.0 + perturbation_at(params, tables, h)
        return rho

    def row(h: float) -> tuple[float, float, float, float]:
        _, p, t, a = atmosphere_state(params.atmosphere, tables, h)
        return math.log(density(h)), math.log(p), t, a

    hs = _adaptive_grid(row, top_altitude_m, table_step_m)
    h_ft, ln_rho, ln_p, t_r, a_fps = [], [], [], [], []
    for h in hs:
        _, p, t, a = atmosphere_state(params.atmosphere, tables, float(h))
        h_ft.append(h / FT_M)
        ln_rho.append(math.log(density(float(h)) / _SLUG_FT3))
        ln_p.append(math.log(p / LBF_FT2_PA))
        t_r.append(t * 1.8)
        a_fps.append(a / FT_M)
    alt = "position/h-sl-ft"
    mach = ('<function name="aero/chute-mach"><quotient><property>velocities/vt-fps'
            "</property>" + _table("aero/chute-a-fps", h_ft, a_fps, False, alt)
            .replace('<function name="aero/chute-a-fps">', "").replace("</function>", "")
            + "</quotient></function>")
    return (f'<planet name="chute">\n'
            f'  <equatorial_radius unit="FT">{r_ft!r}</equatorial_radius>\n'
            f'  <polar_radius unit="FT">{r_ft!r}</polar_radius>\n'
            f'  <rotation_rate unit="RAD/SEC">{float(rotation_rate_rad_s)!r}</rotation_rate>\n'
            f'  <GM unit="FT3/SEC2">{gm_ft!r}</GM>\n  <J2>{float(j2)!r}</J2>\n'
            + _table("atmosphere/override/density", h_ft, ln_rho, True, alt)
            + _table("atmosphere/override/pressure", h_ft, ln_p, True, alt)
            + _table("atmosphere/override/temperature", h_ft, t_r, False, alt)
            + mach + "\n</planet>\n")


def aircraft_xml(params: DynamicsParams, tables: np.ndarray) -> str:
    """The capsule: 1 ft^2, mass from m/A, drag with our C_D(Mach), lift L/D, no moments."""
    mass_slug = params.mass_over_area_kg_m2 / SLUG_KG * FT_M * FT_M  # per ft^2
    cd_mach, cd_values = cd_table(params, tables)
    if cd_mach.size == 1:
        cd = f"<value>{float(cd_values[0])!r}</value>"
    else:
        rows = "\n".join(f"{float(m)!r} {float(c)!r}"
                         for m, c in zip(cd_mach, cd_values, strict=True))
        cd = ('<table><independentVar lookup="row">aero/chute-mach</independentVar>'
              f"<tableData>\n{rows}\n</tableData></table>")
    body = ("<product><property>aero/qbar-psf</property><property>metrics/Sw-sqft</property>"
            f"{cd}</product>")
    drag = (f'<function name="aero/force/chute-drag"><sum>{body}<product>'
            "<property>aero/qbar-psf</property><property>fcs/chute-canopy-cda-ft2</property>"
            "</product></sum></function>")
    lift = (f'<function name="aero/force/chute-lift"><product><value>'
            f"{float(params.lift_to_drag)!r}</value>{body}</product></function>")
    return f"""<?xml version="1.0"?>
<fdm_config name="chute_capsule" version="2.0" release="PRODUCTION">
  <metrics>
    <wingarea unit="FT2"> 1 </wingarea><wingspan unit="FT"> 1 </wingspan>
    <chord unit="FT"> 1 </chord>
    <location name="AERORP" unit="IN"><x>0</x><y>0</y><z>0</z></location>
    <location name="EYEPOINT" unit="IN"><x>0</x><y>0</y><z>0</z></location>
    <location name="VRP" unit="IN"><x>0</x><y>0</y><z>0</z></location>
  </metrics>
  <mass_balance>
    <ixx unit="SLUG*FT2"> 1 </ixx><iyy unit="SLUG*FT2"> 1 </iyy><izz unit="SLUG*FT2"> 1 </izz>
    <emptywt unit="LBS"> {mass_slug * _G_FT!r} </emptywt>
    <location name="CG" unit="IN"><x>0</x><y>0</y><z>0</z></location>
  </mass_balance>
  <ground_reactions/>
  <propulsion/>
  <system name="canopy"><property value="0.0">fcs/chute-canopy-cda-ft2</property></system>
  <aerodynamics>
    <axis name="DRAG">{drag}</axis>
    <axis name="LIFT">{lift}</axis>
    <axis name="PITCH"><function name="aero/moment/chute-pitch"><value>0.0</value></function>
    </axis>
  </aerodynamics>
</fdm_config>
"""


@dataclass
class JsbsimPlant:
    """A JSBSim run of one entry, stepped at ``dt_s`` (AB4 integrators).

    Parameters
    ----------
    params : DynamicsParams
        Planet, atmosphere, vehicle (as the 3-DOF uses them).
    tables : numpy.ndarray
        Their flat tables.
    initial : TrajectoryState
        Entry state.
    dt_s : float
        Step, s.
    top_altitude_m : float
        Highest altitude the atmosphere tables must cover (the entry altitude).
    rotation_rate_rad_s, j2 : float
        The planet's rotation and J2 (0: the planar cross-check's planet at rest). With
        J2, JSBSim's J2 gravity model (``simulation/gravity-model`` 1) is selected.
    latitude_rad, longitude_rad, heading_rad : float
        Where the entry starts and its planet-relative heading (azimuth from north);
        the planar cross-check flies east along the equator.
    wind_east_mps, wind_north_mps : float
        A uniform wind (JSBSim's ``atmosphere/wind-*-fps``, set after the initial
        conditions so that the entry state stays the planet-relative one).
    """

    params: DynamicsParams
    tables: np.ndarray
    initial: TrajectoryState
    dt_s: float
    top_altitude_m: float
    rotation_rate_rad_s: float = 0.0
    j2: float = 0.0
    latitude_rad: float = 0.0
    longitude_rad: float = 0.0
    heading_rad: float = 0.5 * math.pi
    wind_east_mps: float = 0.0
    wind_north_mps: float = 0.0

    def __post_init__(self) -> None:
        check_representable(self.params, self.tables)
        jsbsim = require_jsbsim()
        self._dir = tempfile.TemporaryDirectory(prefix="chute-jsbsim-")
        root = Path(self._dir.name)
        (root / "aircraft" / "chute_capsule").mkdir(parents=True)
        (root / "planet.xml").write_text(planet_xml(
            self.params, self.tables, self.top_altitude_m,
            rotation_rate_rad_s=self.rotation_rate_rad_s, j2=self.j2))
        (root / "aircraft" / "chute_capsule" / "chute_capsule.xml").write_text(
            aircraft_xml(self.params, self.tables))
        with quiet_stdout():
            fdm = jsbsim.FGFDMExec(str(root), None)
            fdm.set_debug_level(0)
            fdm.set_aircraft_path("aircraft")
            planet_ok = fdm.load_planet(str(root / "planet.xml"), False)
            model_ok = planet_ok and fdm.load_model("chute_capsule")
        if not planet_ok:
            raise JsbsimError("JSBSim refused the generated planet file")
        if not model_ok:
            raise JsbsimError("JSBSim refused the generated capsule file")
        s = self.initial
        # initial conditions after the planet (it resets them)
        fdm["ic/h-sl-ft"] = s.altitude_m / FT_M
        fdm["ic/vt-fps"] = s.velocity_mps / FT_M
        fdm["ic/gamma-deg"] = math.degrees(s.flight_path_angle_rad)
        fdm["ic/theta-deg"] = math.degrees(s.flight_path_angle_rad)
        fdm["ic/psi-true-deg"] = math.degrees(self.heading_rad)
        # the planet is a sphere: geodetic and geocentric latitudes are the same
        fdm["ic/lat-geod-deg"] = math.degrees(self.latitude_rad)
        fdm["ic/long-gc-deg"] = math.degrees(self.longitude_rad)
        if self.j2 != 0.0:
            fdm["simulation/gravity-model"] = 1  # J2 (JSBSim's "WGS84" gravity)
        fdm.set_dt(self.dt_s)
        for k in ("rate/translational", "position/translational", "rate/rotational",
                  "position/rotational"):
            fdm[f"simulation/integrator/{k}"] = 5  # Adams-Bashforth 4
        if not fdm.run_ic():
            raise JsbsimError("JSBSim could not initialise the entry state")
        if self.wind_east_mps or self.wind_north_mps:
            # after the initial conditions, which are set without wind, so that the entry
            # state is the planet-relative one (JSBSim's IC would read vt-fps as airspeed)
            fdm["atmosphere/wind-north-fps"] = self.wind_north_mps / FT_M
            fdm["atmosphere/wind-east-fps"] = self.wind_east_mps / FT_M
        self._fdm = fdm
        self._r0 = self.params.planet_radius_m

    def close(self) -> None:
        """Remove the generated files."""
        self._dir.cleanup()

    def step(self) -> None:
        """Advance one step."""
        self._fdm.run()

    def set_canopy(self, cda_over_mass_m2_kg: float) -> None:
        """The canopy's (C_D A)/m, m^2/kg, from the next step on."""
        mass_kg_per_ft2 = self.params.mass_over_area_kg_m2 * FT_M * FT_M
        self._fdm["fcs/chute-canopy-cda-ft2"] = cda_over_mass_m2_kg * mass_kg_per_ft2 / (
            FT_M * FT_M)

    def state(self) -> TrajectoryState:
        """V (m/s), gamma (rad), h (m) and the downrange along the surface (m)."""
        f = self._fdm
        lon = math.radians(f["position/long-gc-deg"])
        return TrajectoryState(f["velocities/vt-fps"] * FT_M,
                               math.radians(f["flight-path/gamma-deg"]),
                               f["position/h-sl-ft"] * FT_M, lon * self._r0)

    def globe(self) -> tuple[float, float, float, float, float, float]:
        """The planet-relative state on the globe: radius (m), longitude, latitude (rad),
        speed (m/s), flight-path angle and heading (rad), as
        :class:`sim.physics.rotating.RotatingState` orders them."""
        f = self._fdm
        # the planet-relative velocity, north, east, down (vt-fps is the airspeed)
        vn, ve, vd = (f["velocities/v-north-fps"], f["velocities/v-east-fps"],
                      f["velocities/v-down-fps"])
        horizontal = math.hypot(vn, ve)
        return (f["position/radius-to-vehicle-ft"] * FT_M,
                math.radians(f["position/long-gc-deg"]), math.radians(f["position/lat-gc-deg"]),
                math.hypot(horizontal, vd) * FT_M, math.atan2(-vd, horizontal),
                math.atan2(ve, vn) % (2.0 * math.pi))

    def drag_per_mass_mps2(self) -> float:
        """Aerodynamic drag over mass in this frame (what an axial accelerometer senses)."""
        f = self._fdm
        # wind-axis x force: JSBSim reports the drag as positive
        return f["forces/fwx-aero-lbs"] * LBF_N / (f["inertia/mass-slugs"] * SLUG_KG)

    def mach(self) -> float:
        """V / a(h) with our speed of sound."""
        return float(self._fdm["aero/chute-mach"])

    def lift_per_mass_mps2(self) -> float:
        """Aerodynamic lift over mass in this frame (wind-axis z force, up positive)."""
        f = self._fdm
        return -f["forces/fwz-aero-lbs"] * LBF_N / (f["inertia/mass-slugs"] * SLUG_KG)


class JsbsimFlight:
    """The JSBSim plant's state in the closed loop: the running FDM, the vehicle alone,
    the canopy's (C_D A)/m acting now, and the JSBSim steps per tick."""

    def __init__(self, fdm: JsbsimPlant, body: DynamicsParams, substeps: int) -> None:
        self.fdm = fdm
        self.body = body
        self.canopy_cda_over_mass_m2_kg = 0.0
        self.substeps = substeps


def plant_state(plant: JsbsimFlight) -> TrajectoryState:
    """JSBSim's state at t_k."""
    return plant.fdm.state()


def plant_aero(plant: JsbsimFlight, state: TrajectoryState, tables: np.ndarray) -> AeroConditions:
    """Our atmosphere's conditions at JSBSim's state, with JSBSim's aerodynamic drag and
    lift over mass (what the IMU reads and the true peak is taken from)."""
    ours = aero_conditions(state, plant.body._replace(
        parachute_cda_over_mass_m2_kg=plant.canopy_cda_over_mass_m2_kg), tables)
    return ours._replace(drag_per_mass_mps2=plant.fdm.drag_per_mass_mps2(),
                         lift_per_mass_mps2=plant.fdm.lift_per_mass_mps2())


def plant_sensed(plant: JsbsimFlight, state: TrajectoryState, aero: AeroConditions,
                 tables: np.ndarray, k: int, opts: FlightOptions) -> AeroConditions:
    """The IMU samples at t_k (no jitter: :func:`fly_with_jsbsim` refuses it)."""
    return aero


def plant_advance(plant: JsbsimFlight, state: TrajectoryState, aero: AeroConditions,
                  tables: np.ndarray, canopy_changed: bool, canopy_cda_over_mass_m2_kg: float,
                  opts: FlightOptions) -> JsbsimFlight:
    """``substeps`` JSBSim steps, the canopy set first if it changed."""
    if canopy_changed:
        plant.canopy_cda_over_mass_m2_kg = canopy_cda_over_mass_m2_kg
        plant.fdm.set_canopy(canopy_cda_over_mass_m2_kg)
    for _ in range(plant.substeps):
        plant.fdm.step()
    return plant


def plant_track(plant: JsbsimFlight) -> Track:
    """JSBSim flies the planar cross-check's plane: no position on a globe (NaN)."""
    return Track(math.nan, math.nan, math.nan)


#: JSBSim's hooks for the closed loop.
JSBSIM = Plant(state=plant_state, aero=plant_aero, sensed=plant_sensed, advance=plant_advance,
               track=plant_track)
#: The closed loop with JSBSim as the plant and the on-board trigger.
fly_jsbsim = specialise("fly_jsbsim", JSBSIM, ONBOARD)


def fly_with_jsbsim(flight: PreparedFlight) -> tuple[FlightOutcome, np.ndarray]:
    """The closed loop (:func:`sim.closedloop.loop.closed_loop`) with JSBSim as the plant:
    the same IMU, trigger, commands, canopy and stop rules; the IMU reads JSBSim's
    aerodynamic force over mass.

    Returns
    -------
    (FlightOutcome, event log array)

    Raises
    ------
    JsbsimError
        Sample jitter (it needs the plant between samples), or a config JSBSim
        cannot represent.
    """
    setup, tables, imu_faults, commands = flight
    opts = setup.options
    if opts.sample_jitter_fraction > 0.0:
        raise JsbsimError("sample_jitter_fraction needs the plant between samples; the JSBSim "
                          "plant cannot represent it")
    n_sub = opts.rk4_substeps
    fdm = JsbsimPlant(setup.plant, tables, setup.initial, 1.0 / (opts.sample_rate_hz * n_sub),
                      setup.initial.altitude_m)
    log = np.zeros((opts.max_ticks + 2 + commands.shape[0], len(EVENT_COLUMNS)))
    try:
        outcome = fly_jsbsim(JsbsimFlight(fdm, setup.plant, n_sub), onboard_computer(setup.fsw),
                             setup, tables, imu_faults, commands,
                             np.zeros((0, len(HISTORY_COLUMNS))), log)
    finally:
        fdm.close()
    return outcome, log


def run_jsbsim(scenario: Scenario) -> RunResult:
    """One closed-loop run of a scenario with JSBSim as the plant (:func:`fly_with_jsbsim`)."""
    out, log = fly_with_jsbsim(prepare(scenario))
    return result_from_outcome(scenario, out, log)

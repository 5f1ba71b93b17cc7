"""The 3-DOF simulator against JSBSim on identical physics (issue 7's cross-check).

Each case flies the same entry twice at the same step: the project's RK4
(:func:`sim.physics.trajectory.integrate_fixed`) and JSBSim (:mod:`sim.jsbsim.plant`,
Adams-Bashforth 4), both to Mach 1.5 or the ground, and compares, sample by
sample: the peak of the sensed D/m (relative) and its time, the velocity at the
post-peak 12% crossing, the time of Mach 2, and the largest differences in
velocity (relative) and altitude. Limits are the issue's.

The rotating cross-check (:func:`compare_rotating`, issue 28) flies a scenario's
entry over its rotating planet, with and without J2: the project's rotating
equations (:mod:`sim.closedloop.globe`, RK4) against JSBSim integrating in its
inertial frame over the same rotating sphere (JSBSim's own Coriolis and centripetal
terms, its J2 gravity model). It compares the same peak and velocity, and the
position and direction on the globe (:data:`ROTATING_LIMITS`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sim.closedloop.globe import (
    GlobeState,
    globe_aero,
    globe_initial,
    globe_rhs,
    globe_rk4_from,
    planar_view,
    planet_motion,
)
from sim.closedloop.scenario import load_scenario, parse_settings, relative_entry
from sim.jsbsim.plant import JsbsimPlant
from sim.physics.atmosphere import load_atmosphere
from sim.physics.dynamics import TrajectoryState, aero_conditions, rk4_step
from sim.physics.entry import EntryCase
from sim.physics.vehicle import load_vehicle

LIMITS = {"peak_rel": 1e-4, "peak_time_s": 0.01, "velocity_at_12pct_mps": 0.15,
          "mach2_time_s": 0.01, "velocity_rel": 1e-4, "altitude_m": 1.5}
RATIO = 0.12
STOP_MACH = 1.5


@dataclass(frozen=True)
class CrossCase:
    """One comparison: atmosphere, entry angle, sample rate."""

    atmosphere: str
    entry_angle_deg: float
    rate_hz: float
    entry_velocity_mps: float = 7620.0
    entry_altitude_m: float = 331_927.2

    @property
    def name(self) -> str:
        """``J -60 1000 Hz``."""
        return f"{self.atmosphere} {self.entry_angle_deg:g} {self.rate_hz:g} Hz"


def default_cases() -> list[CrossCase]:
    """Ten entries (Earth US 1962, Kaplan G-J, -20 to -90 deg), each at 100 Hz and 1 kHz."""
    base = [("J", -20.0), ("J", -40.0), ("J", -60.0), ("J", -90.0), ("G", -60.0),
            ("H", -60.0), ("I", -60.0), ("I", -30.0), ("us1962", -30.0), ("us1962", -60.0)]
    return [CrossCase(a, g, r) for a, g in base for r in (100.0, 1000.0)]


@dataclass
class Flight:
    """Sampled history of one plant."""

    time_s: list[float] = field(default_factory=list)
    velocity_mps: list[float] = field(default_factory=list)
    altitude_m: list[float] = field(default_factory=list)
    decel_mps2: list[float] = field(default_factory=list)
    mach: list[float] = field(default_factory=list)


def _entry(case: CrossCase) -> EntryCase:
    atm = load_atmosphere(case.atmosphere)
    h0 = min(case.entry_altitude_m, atm.max_altitude_m)
    return EntryCase(atm, load_vehicle("paper_capsule"), case.entry_velocity_mps,
                     math.radians(case.entry_angle_deg), h0)


def fly_3dof(case: CrossCase) -> Flight:
    """The project's RK4 at 1/rate."""
    entry = _entry(case)
    p, tables = entry.plant()
    s = entry.initial_state()
    dt = 1.0 / case.rate_hz
    out = Flight()
    k = 0
    while True:
        a = aero_conditions(s, p, tables)
        _record(out, k * dt, s, a.drag_per_mass_mps2, a.mach)
        if a.mach < STOP_MACH or s.altitude_m <= entry.floor_altitude_m or k > 10_000_000:
            return out
        s = rk4_step(s, dt, p, tables)
        k += 1


def fly_jsbsim(case: CrossCase) -> Flight:
    """JSBSim at 1/rate on the same physics."""
    entry = _entry(case)
    p, tables = entry.plant()
    s0 = entry.initial_state()
    plant = JsbsimPlant(p, tables, s0, 1.0 / case.rate_hz, s0.altitude_m)
    out = Flight()
    try:
        k = 0
        while True:
            s = plant.state()
            a0 = aero_conditions(s0, p, tables)
            d = plant.drag_per_mass_mps2() if k else a0.drag_per_mass_mps2
            m = plant.mach() if k else a0.mach
            _record(out, k / case.rate_hz, s, d, m)
            if m < STOP_MACH or s.altitude_m <= entry.floor_altitude_m or k > 10_000_000:
                return out
            plant.step()
            k += 1
    finally:
        plant.close()


def _record(out: Flight, t: float, s: TrajectoryState, d: float, m: float) -> None:
    out.time_s.append(t)
    out.velocity_mps.append(s.velocity_mps)
    out.altitude_m.append(s.altitude_m)
    out.decel_mps2.append(d)
    out.mach.append(m)


def _crossing(t: np.ndarray, y: np.ndarray, level: float, start: int) -> float:
    """Interpolated time where y first falls to ``level`` after index ``start``."""
    for i in range(start, len(y) - 1):
        if y[i] > level >= y[i + 1]:
            w = (y[i] - level) / (y[i] - y[i + 1])
            return float(t[i] + w * (t[i + 1] - t[i]))
    return math.nan


def compare(case: CrossCase) -> dict[str, Any]:
    """The case's measured differences, limits and verdict."""
    a = fly_3dof(case)
    b = fly_jsbsim(case)
    n = min(len(a.time_s), len(b.time_s))
    ta = np.array(a.time_s)
    tb = np.array(b.time_s)
    da, db = np.array(a.decel_mps2), np.array(b.decel_mps2)
    ia, ib = int(np.argmax(da)), int(np.argmax(db))
    va, vb = np.array(a.velocity_mps), np.array(b.velocity_mps)
    ca = _crossing(ta, da, RATIO * da[ia], ia)
    cb = _crossing(tb, db, RATIO * db[ib], ib)
    v12a = float(np.interp(ca, ta, va)) if math.isfinite(ca) else math.nan
    v12b = float(np.interp(cb, tb, vb)) if math.isfinite(cb) else math.nan
    m2a = _crossing(ta, np.array(a.mach), 2.0, 0)
    m2b = _crossing(tb, np.array(b.mach), 2.0, 0)
    got = {
        "peak_rel": abs(db[ib] / da[ia] - 1.0),
        "peak_time_s": abs(tb[ib] - ta[ia]),
        "velocity_at_12pct_mps": abs(v12b - v12a),
        "mach2_time_s": abs(m2b - m2a),
        "velocity_rel": float(np.max(np.abs(vb[:n] / va[:n] - 1.0))),
        "altitude_m": float(np.max(np.abs(np.array(b.altitude_m[:n]) - np.array(
            a.altitude_m[:n])))),
    }
    passed = all(math.isfinite(v) and v <= LIMITS[k] for k, v in got.items())
    return {"name": case.name, "passed": passed, **got, "limits": LIMITS,
            "peak_decel_mps2": float(da[ia]), "velocity_at_12pct_3dof_mps": v12a,
            "mach2_time_3dof_s": m2a, "samples": n}


#: The rotating cross-check's limits: the planar check's on what both share (peak,
#: velocity, altitude as radius), and the position on the globe held to the altitude's
#: 1.5 m; the flight-path angle and heading to 1e-4 deg (a 1e-4 deg turn held over the
#: 100 km a Pathfinder-class entry flies after its peak moves it 0.2 m)
ROTATING_LIMITS = {"peak_rel": 1e-4, "peak_time_s": 0.01, "velocity_rel": 1e-4,
                   "radius_m": 1.5, "ground_m": 1.5, "flight_path_angle_deg": 1e-4,
                   "heading_deg": 1e-4}


@dataclass(frozen=True)
class RotatingCase:
    """One rotating comparison: a scenario's entry (with settings laid over it), at a
    sample rate, with or without the planet's J2."""

    scenario: str
    rate_hz: float = 100.0
    j2: bool = True
    settings: tuple[str, ...] = ()
    #: a uniform wind (east, north), m/s: a [wind] profile for ours, JSBSim's own for it
    wind_mps: tuple[float, float] = (0.0, 0.0)

    @property
    def name(self) -> str:
        """``pathfinder_class J2 100 Hz``."""
        extra = "".join(f" {s}" for s in self.settings)
        if self.wind_mps != (0.0, 0.0):
            extra += f" wind E {self.wind_mps[0]:g} N {self.wind_mps[1]:g} m/s"
        return f"{self.scenario}{extra} {'J2' if self.j2 else 'no J2'} {self.rate_hz:g} Hz"


def rotating_cases() -> list[RotatingCase]:
    """The example missions' converted entries (west-south-west at 22.6 N, east-north-east
    at 22.3 N), with and without J2, one northbound at 60 N where the Coriolis term
    turns the track most, and one in a 47 m/s wind blowing across its track."""
    return [RotatingCase("pathfinder_class"), RotatingCase("pathfinder_class", j2=False),
            RotatingCase("viking_class"),
            RotatingCase("pathfinder_class",
                         settings=("entry.latitude_deg=60", "entry.heading_deg=0")),
            RotatingCase("pathfinder_class", wind_mps=(-40.0, 25.0))]


def fly_rotating_pair(case: RotatingCase, jsbsim_rotation: bool = True, jsbsim_j2: bool = True,
                      jsbsim_wind: bool = True) -> tuple[np.ndarray, np.ndarray, float]:
    """Both flights of ``case``: rows of (t, r, lon, lat, V, gamma, psi, D/m, Mach), ours
    then JSBSim's, to Mach 1.5 or the ground, and the planet's radius. With
    ``jsbsim_rotation``, ``jsbsim_j2`` or ``jsbsim_wind`` False JSBSim leaves that term
    out (the check's controls: each must fail it)."""
    east, north = case.wind_mps
    wind = () if (east, north) == (0.0, 0.0) else (
        f"wind.table_km=[[0, {east!r}, {north!r}], [1000, {east!r}, {north!r}]]",
        "entry.model=rotating")
    sc = load_scenario(case.scenario, overrides=parse_settings([*case.settings, *wind]))
    params, tables = sc.case.plant()
    planet = sc.case.atmosphere.planet
    j2 = planet.j2 if case.j2 else 0.0
    offset = tables.size
    tables = np.concatenate([tables, np.asarray(sc.wind, float).ravel()])
    motion = planet_motion(params, planet.rotation_rate_rad_s, j2, offset, len(sc.wind))
    start = relative_entry(sc.entry, planet, sc.case.entry_altitude_m)
    dt = 1.0 / case.rate_hz
    floor = sc.case.floor_altitude_m

    def row(t: float, g: tuple[float, ...], d: float, m: float) -> list[float]:
        return [t, *g, d, m]

    ours: list[list[float]] = []
    s: GlobeState = globe_initial(start)
    for k in range(10_000_000):
        a = globe_aero(s, params, motion, tables)
        ours.append(row(k * dt, tuple(s)[:6], a.drag_per_mass_mps2, a.mach))
        if a.mach < STOP_MACH or s.radius_m - params.planet_radius_m <= floor:
            break
        s = globe_rk4_from(s, globe_rhs(s, params, motion, tables), dt, params, motion, tables)
    s0 = planar_view(globe_initial(start), params)
    plant = JsbsimPlant(params, tables, s0, dt, s0.altitude_m,
                        rotation_rate_rad_s=planet.rotation_rate_rad_s if jsbsim_rotation
                        else 0.0, j2=j2 if jsbsim_j2 else 0.0, latitude_rad=start.latitude_rad,
                        longitude_rad=start.longitude_rad, heading_rad=start.heading_rad,
                        wind_east_mps=east if jsbsim_wind else 0.0,
                        wind_north_mps=north if jsbsim_wind else 0.0)
    a0 = globe_aero(globe_initial(start), params, motion, tables)
    theirs: list[list[float]] = []
    try:
        for k in range(len(ours)):
            d = plant.drag_per_mass_mps2() if k else a0.drag_per_mass_mps2
            m = plant.mach() if k else a0.mach
            theirs.append(row(k * dt, plant.globe(), d, m))
            plant.step()
    finally:
        plant.close()
    return np.array(ours), np.array(theirs), params.planet_radius_m


def _wrapped(x: np.ndarray) -> np.ndarray:
    """An angle difference in (-pi, pi]."""
    return (x + math.pi) % (2.0 * math.pi) - math.pi


def rotating_differences(a: np.ndarray, b: np.ndarray, radius_m: float) -> dict[str, float]:
    """The largest differences between two flights' rows (:func:`fly_rotating_pair`)."""
    ia, ib = int(np.argmax(a[:, 7])), int(np.argmax(b[:, 7]))
    lat_a, lat_b = a[:, 3], b[:, 3]
    dlon = _wrapped(b[:, 2] - a[:, 2])
    # great-circle distance between the two positions (haversine: exact for small angles)
    h = (np.sin(0.5 * (lat_b - lat_a)) ** 2
         + np.cos(lat_a) * np.cos(lat_b) * np.sin(0.5 * dlon) ** 2)
    ground = 2.0 * radius_m * np.arcsin(np.sqrt(np.clip(h, 0.0, 1.0)))
    return {
        "peak_rel": float(abs(b[ib, 7] / a[ia, 7] - 1.0)),
        "peak_time_s": float(abs(b[ib, 0] - a[ia, 0])),
        "velocity_rel": float(np.max(np.abs(b[:, 4] / a[:, 4] - 1.0))),
        "radius_m": float(np.max(np.abs(b[:, 1] - a[:, 1]))),
        "ground_m": float(np.max(ground)),
        "flight_path_angle_deg": float(np.degrees(np.max(np.abs(b[:, 5] - a[:, 5])))),
        "heading_deg": float(np.degrees(np.max(np.abs(_wrapped(b[:, 6] - a[:, 6]))))),
    }


def compare_rotating(case: RotatingCase) -> dict[str, Any]:
    """The rotating case's measured differences, limits and verdict."""
    a, b, radius = fly_rotating_pair(case)
    got = rotating_differences(a, b, radius)
    passed = all(math.isfinite(v) and v <= ROTATING_LIMITS[k] for k, v in got.items())
    ia = int(np.argmax(a[:, 7]))
    return {"name": case.name, "passed": passed, **got, "limits": ROTATING_LIMITS,
            "peak_decel_mps2": float(a[ia, 7]), "peak_time_3dof_s": float(a[ia, 0]),
            "samples": int(a.shape[0]), "flown_s": float(a[-1, 0])}

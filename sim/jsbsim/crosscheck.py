"""The 3-DOF simulator against JSBSim on identical physics (issue 7's cross-check).

Each case flies the same entry twice at the same step: the project's RK4
(:func:`sim.physics.trajectory.integrate_fixed`) and JSBSim (:mod:`sim.jsbsim.plant`,
Adams-Bashforth 4), both to Mach 1.5 or the ground, and compares, sample by
sample: the peak of the sensed D/m (relative) and its time, the velocity at the
post-peak 12% crossing, the time of Mach 2, and the largest differences in
velocity (relative) and altitude. Limits are the issue's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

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

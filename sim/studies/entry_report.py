"""One entry flown point-mass and read at its events: what ``chute trajectory`` reports.

The case is integrated with the fixed-step RK4 (:func:`sim.physics.trajectory.integrate_fixed`)
and its events found both ways (continuous and on the sample grid,
:func:`sim.physics.trajectory.find_events`): the peak of D/m and the post-peak crossing
of ``ratio`` times it (second note Eq 7), each with its state in SI and the note's units.
"""

from __future__ import annotations

import math
from typing import Any

from sim.physics.entry import EntryCase
from sim.physics.heating import hyperflo_reference
from sim.physics.trajectory import find_events, integrate_fixed
from sim.units import FT_M, G0_MPS2


def event_point(p: Any) -> dict[str, Any] | None:
    """An event's state as JSON: SI, feet and g beside it (None for an event not reached)."""
    if p is None:
        return None
    return {
        "time_s": p.time_s, "tick": p.tick, "velocity_mps": p.velocity_mps,
        "velocity_fps": p.velocity_mps / FT_M, "altitude_m": p.altitude_m,
        "altitude_ft": p.altitude_m / FT_M,
        "flight_path_angle_deg": math.degrees(p.flight_path_angle_rad),
        "sensed_decel_mps2": p.sensed_decel_mps2,
        "sensed_decel_g": p.sensed_decel_mps2 / G0_MPS2,
        "mach": p.mach, "dynamic_pressure_pa": p.dynamic_pressure_pa,
        "density_kg_m3": p.density_kg_m3, "heating_ratio_n3": p.heating_ratio_n3,
        "heating_ratio_n3_5": p.heating_ratio_n3_5,
    }


def entry_report(case: EntryCase, *, ratio: float, dt_s: float, max_time_s: float,
                 sample_rate_hz: float) -> dict[str, Any]:
    """Fly ``case`` and read its events.

    Parameters
    ----------
    case : EntryCase
        The entry (atmosphere, vehicle, entry state, gravity and planet models).
    ratio : float
        The deploy ratio a/a_max, in (0, 1).
    dt_s : float
        The RK4 step, s.
    max_time_s : float
        The longest flight, s.
    sample_rate_hz : float
        The accelerometer's rate for the sampled events, Hz (a whole number of steps).

    Returns
    -------
    dict
        ``end_reason``, ``end_time_s`` (s), ``peak``, ``peak_sampled``, ``crossing``,
        ``crossing_sampled`` (each :func:`event_point`) and ``skipped_out``.
    """
    params, tables = case.plant()
    traj = integrate_fixed(params, tables, case.initial_state(), dt_s, max_time_s,
                           stop_altitude_m=case.floor_altitude_m,
                           ceiling_altitude_m=case.atmosphere.max_altitude_m)
    ev = find_events(traj, params, tables, ratio, sample_rate_hz, hyperflo_reference())
    return {
        "end_reason": traj.end_reason, "end_time_s": float(traj.time_s[-1]),
        "peak": event_point(ev.peak), "peak_sampled": event_point(ev.peak_sampled),
        "crossing": event_point(ev.crossing),
        "crossing_sampled": event_point(ev.crossing_sampled), "skipped_out": ev.skipped_out,
    }

"""Inertial and planet-relative entry states over a rotating planet.

An entry state is published either in an inertial frame (orbit determination
gives the velocity the vehicle has against the stars) or relative to the rotating
planet (what the atmosphere, and so the drag, sees). Both describe the same
position at the same epoch, in the planet's body-fixed latitude and longitude;
their velocities differ by the planet's surface velocity there,

    v_rel = v_inertial - omega x r,

and omega x r points due east with magnitude omega r cos(latitude) (a spherical
position; latitude is planetocentric). In the local east-north-up frame a speed V,
flight-path angle gamma (above the local horizontal) and heading psi (azimuth,
clockwise from north) have the components

    east = V cos(gamma) sin(psi),  north = V cos(gamma) cos(psi),  up = V sin(gamma),

so only the east component changes (Vinh, Busemann and Culp, *Hypersonic and
Planetary Entry Flight Mechanics*, 1980, ch. 2, the relation between the inertial
and the relative velocity). :func:`inertial_to_relative` and
:func:`relative_to_inertial` are each other's inverse to rounding.

Checked against a published pair (``tests/unit/test_frames.py``): Mars Pathfinder's
orbit-determination entry state (Spencer et al. 1998, AAS 98-146, table 1) at
7,264.2 m/s inertial, -14.0610 deg, azimuth 253.1479 deg, r = 3,522.2 km at
22.6303 deg N, with Mars's rotation (:data:`MARS_ROTATION_RATE_RAD_S`), is
7,478.63 m/s, -13.6499 deg, 253.6746 deg relative to Mars.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

#: Mars's sidereal rotation rate, rad/s: 350.89198226 deg per day (IAU WGCCRE 2015,
#: Archinal et al. 2018, Celest. Mech. Dyn. Astron. 130:22) = 7.0882181e-5 rad/s
#: (the NSSDCA Mars fact sheet's sidereal day, 24.6229 h, gives 7.08824e-5). The
#: planet files carry it as ``rotation_rate_deg_day`` (``configs/planets/mars_mean.toml``).
MARS_ROTATION_RATE_RAD_S = math.radians(350.89198226) / 86400.0


class EntryState(NamedTuple):
    """A vehicle's position and velocity at one epoch, in one frame.

    Attributes
    ----------
    radius_m : float
        Distance from the planet's centre, m.
    latitude_rad : float
        Planetocentric latitude, rad (north positive).
    longitude_rad : float
        Body-fixed longitude at the epoch, rad (east positive).
    speed_mps : float
        Speed in the state's frame, m/s (> 0).
    flight_path_angle_rad : float
        Angle of the velocity above the local horizontal, rad (entry is negative).
    heading_rad : float
        Azimuth of the velocity's horizontal part, rad, clockwise from north.
    """

    radius_m: float
    latitude_rad: float
    longitude_rad: float
    speed_mps: float
    flight_path_angle_rad: float
    heading_rad: float


def _east_north_up(state: EntryState) -> tuple[float, float, float]:
    horizontal = state.speed_mps * math.cos(state.flight_path_angle_rad)
    return (horizontal * math.sin(state.heading_rad), horizontal * math.cos(state.heading_rad),
            state.speed_mps * math.sin(state.flight_path_angle_rad))


def _from_east_north_up(state: EntryState, east: float, north: float, up: float,
                        surface_mps: float) -> EntryState:
    speed = math.sqrt(east * east + north * north + up * up)
    # below rounding of the speeds subtracted, the direction is rounding noise
    if not speed > 1e-12 * (state.speed_mps + abs(surface_mps)):
        raise ValueError("the converted speed is zero: the vehicle moves with the planet's "
                         "surface, and its flight-path angle and heading are undefined")
    heading = math.atan2(east, north) % (2.0 * math.pi) if (east or north) else state.heading_rad
    return state._replace(speed_mps=speed, flight_path_angle_rad=math.asin(up / speed),
                          heading_rad=heading)


def surface_speed_mps(radius_m: float, latitude_rad: float, rotation_rate_rad_s: float) -> float:
    """The eastward speed of the rotating frame at a point, omega r cos(latitude), m/s."""
    return rotation_rate_rad_s * radius_m * math.cos(latitude_rad)


def inertial_to_relative(state: EntryState, rotation_rate_rad_s: float) -> EntryState:
    """The planet-relative state of an inertial one (same position and epoch).

    Parameters
    ----------
    state : EntryState
        Speed, flight-path angle and heading against the inertial frame.
    rotation_rate_rad_s : float
        The planet's sidereal rotation rate, rad/s (eastward positive).

    Returns
    -------
    EntryState
        Speed, flight-path angle and heading relative to the rotating planet:
        v_rel = v_inertial - omega x r (module docstring).
    """
    east, north, up = _east_north_up(state)
    surface = surface_speed_mps(state.radius_m, state.latitude_rad, rotation_rate_rad_s)
    return _from_east_north_up(state, east - surface, north, up, surface)


def relative_to_inertial(state: EntryState, rotation_rate_rad_s: float) -> EntryState:
    """The inertial state of a planet-relative one: v_inertial = v_rel + omega x r.

    The inverse of :func:`inertial_to_relative` (same parameters, frames swapped).
    """
    east, north, up = _east_north_up(state)
    surface = surface_speed_mps(state.radius_m, state.latitude_rad, rotation_rate_rad_s)
    return _from_east_north_up(state, east + surface, north, up, surface)


def entry_state_record(frame: str, relative: EntryState, inertial_speed_mps: float | None,
                       latitude_rad: float | None, longitude_rad: float | None,
                       heading_given: bool) -> dict[str, Any]:
    """An entry state in both frames as the ``--json`` outputs report it (``entry_state``).

    Keys: ``frame`` (the one the state was given in), ``relative_velocity_mps``,
    ``relative_flight_path_angle_deg`` and ``relative_heading_deg`` (what is flown),
    ``inertial_velocity_mps``, ``latitude_deg``, ``longitude_deg`` and ``radius_m``
    (from the planet's centre). A value that was not given, or needs one that was not,
    is None.

    Parameters
    ----------
    frame : str
        ``"relative"`` or ``"inertial"``: the frame the state was given in.
    relative : EntryState
        The planet-relative state.
    inertial_speed_mps : float or None
        The inertial speed, m/s (None: unknown).
    latitude_rad, longitude_rad : float or None
        As given.
    heading_given : bool
        Whether the heading was given (else ``relative_heading_deg`` is None).
    """
    def degrees(x: float | None) -> float | None:
        return None if x is None else math.degrees(x)

    return {"frame": frame, "relative_velocity_mps": relative.speed_mps,
            "relative_flight_path_angle_deg": math.degrees(relative.flight_path_angle_rad),
            "relative_heading_deg": math.degrees(relative.heading_rad) if heading_given else None,
            "inertial_velocity_mps": inertial_speed_mps, "latitude_deg": degrees(latitude_rad),
            "longitude_deg": degrees(longitude_rad), "radius_m": relative.radius_m}

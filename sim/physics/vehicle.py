"""Entry vehicle: mass per area, drag coefficient against Mach, lift-to-drag.

Read from ``configs/vehicles/*.toml``. Two drag forms:

* constant C_D: ``m_over_cda_slug_ft2`` (or ``_kg_m2``), the ballistic
  parameter m/(C_D A) of the second note;
* C_D(Mach): ``mass_over_area_kg_m2`` (m/A) and ``cd_mach_table`` rows
  ``[Mach, C_D]``, linear between rows. A table may start above Mach 0 only
  with ``cd_below_table`` chosen: ``"hold"`` keeps the first row's C_D down to
  Mach 0 (a blunt body's subsonic C_D changes little), ``"error"`` (the
  default) refuses the table, since every run slows through subsonic speed
  after the deploy. A run whose Mach leaves the top of the table is rejected
  before it starts (see :func:`check_mach_range`).

Instead of m/A or m/(C_D A), a vehicle may give what a designer has:
``mass_kg`` with ``diameter_m`` (A = pi D^2 / 4) or ``reference_area_m2``,
and either ``cd_mach_table`` or a constant ``drag_coefficient``; the
parameter is then derived (m/A, or m/(C_D A)).
* ``drag = "cone"``: a sharp cone's forebody pressure drag from the
  Taylor-Maccoll solver (:func:`sim.gas.cone.cone_drag_table`, perfect gas of
  ``cone_gamma``) from ``cone_from_mach`` up, and the file's
  ``cd_mach_table`` below it: the attached-shock solution does not exist at
  low supersonic and subsonic speeds, so that part stays the user's to give.
  ``cone_from_mach`` below the shock-attachment Mach of the half-angle is an
  error naming that Mach.

Aerodynamics against angle of attack (optional; the accelerometer's
``force_direction`` law needs them, :mod:`sim.physics.aerodynamics`):

* ``aero_model = "sphere_cone"``: modified Newtonian over a spherical nose of
  ``nose_radius_over_diameter`` blending into a cone of
  ``forebody_half_angle_<deg|rad>`` (omit it for a spherical cap cut at the
  base), with ``cp_max`` (default 1.8394, gamma 1.4 at Mach -> infinity);
* ``aero_model = "table"``: ``aero_table`` rows ``[alpha_deg, C_A, C_N]`` from
  alpha = 0, strictly increasing, linear between rows; beyond the last row the
  reading factor holds its last value.

Both are taken as independent of Mach (Newtonian flow is; a table with Mach
columns is not supported). The vehicle keeps the reading factor
C_A / (C_A cos a + C_N sin a) on the IMU's 0..60 deg grid (``force_direction``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sim.config import ConfigError, Field, configs_dir, load_toml, parse_table


@dataclass(frozen=True)
class Vehicle:
    """Aerodynamic description of a point-mass entry vehicle.

    Attributes
    ----------
    name : str
        Registry name.
    mass_over_area_kg_m2 : float
        m/A, kg/m^2; with constant C_D this is m/(C_D A) and the C_D table is [1].
    cd_mach : numpy.ndarray
        Mach breakpoints of the C_D table.
    cd_values : numpy.ndarray
        C_D at the breakpoints.
    lift_to_drag : float
        L/D (lift in the trajectory plane, positive up).
    """

    name: str
    mass_over_area_kg_m2: float
    cd_mach: np.ndarray
    cd_values: np.ndarray
    lift_to_drag: float = 0.0
    description: str = ""
    #: reading / drag on the IMU's angle-of-attack grid (0..60 deg by 1 deg), if the
    #: vehicle declares aerodynamics (module docstring); None otherwise
    force_direction: tuple[float, ...] | None = None
    aero_description: str = ""

    @property
    def constant_cd(self) -> bool:
        """True when drag is m/(C_D A) with constant C_D."""
        return self.cd_mach.size == 1

    def check_mach_range(self, max_mach: float) -> None:
        """Reject a run whose Mach exceeds the C_D table.

        Parameters
        ----------
        max_mach : float
            Largest Mach number the run can reach (entry Mach with margin).
        """
        if not self.constant_cd and max_mach > float(self.cd_mach[-1]):
            raise ConfigError(
                f"vehicle '{self.name}': cd_mach_table ends at Mach {self.cd_mach[-1]:.6g} "
                f"but the run reaches Mach {max_mach:.6g}; extend the table"
            )


def constant_cd_vehicle(
    m_over_cda_kg_m2: float, lift_to_drag: float = 0.0, name: str = "custom"
) -> Vehicle:
    """A vehicle with constant C_D given by its ballistic parameter m/(C_D A), kg/m^2."""
    if not (m_over_cda_kg_m2 > 0.0 and np.isfinite(m_over_cda_kg_m2)):
        raise ConfigError(
            f"m_over_cda = {m_over_cda_kg_m2!r} kg/m^2 must be finite and > 0"
        )
    return Vehicle(name, float(m_over_cda_kg_m2), np.zeros(1), np.ones(1), float(lift_to_drag))


_FIELDS = [
    Field("m_over_cda", "mass_per_area", 0.0, 1e5, required=False, open_minimum=True,
          description="ballistic parameter m/(C_D A), constant C_D"),
    Field("mass_over_area", "mass_per_area", 0.0, 1e6, required=False, open_minimum=True,
          description="m/A, with cd_mach_table"),
    Field("cd_mach_table", "table", 0.0, 10.0, required=False, open_minimum=True,
          description="rows [Mach, C_D], Mach strictly increasing, C_D in (0, 10]"),
    Field("mass", "mass", 0.0, 1e7, required=False, open_minimum=True,
          description="entry mass, with diameter_* or reference_area_* (m/A derived)"),
    Field("diameter", "length", 0.0, 100.0, required=False, open_minimum=True,
          description="reference (maximum) diameter: A = pi D^2 / 4"),
    Field("reference_area", "area", 0.0, 1e4, required=False, open_minimum=True,
          description="reference area A (instead of diameter_*)"),
    Field("drag_coefficient", "dimensionless", 0.0, 10.0, required=False, open_minimum=True,
          description="constant C_D, with mass_* and an area (m/(C_D A) derived)"),
    Field("cd_below_table", "text", required=False, default="error", choices=("error", "hold"),
          description="below cd_mach_table's first Mach: hold its C_D, or refuse a table "
                      "that does not start at Mach 0"),
    Field("lift_to_drag", "dimensionless", -2.0, 2.0, required=False, default=0.0,
          description="L/D"),
    Field("drag", "text", required=False, default="", choices=("", "constant", "table", "cone"),
          description="drag model (default: constant or table, by the keys given)"),
    Field("cone_half_angle", "angle", 0.0, 1.4, required=False, open_minimum=True,
          description="sharp-cone half-angle, with drag = cone"),
    Field("cone_gamma", "dimensionless", 1.0, 5.0 / 3.0, required=False, default=1.4,
          open_minimum=True, description="ratio of specific heats for the cone table"),
    Field("cone_from_mach", "dimensionless", 1.0, 50.0, required=False, open_minimum=True,
          description="the cone table's first Mach (the file's table below it)"),
    Field("cone_to_mach", "dimensionless", 1.0, 100.0, required=False, default=40.0,
          open_minimum=True, description="the cone table's last Mach"),
    Field("description", "text", required=False, default=""),
    Field("aero_model", "text", required=False, default="", choices=("", "sphere_cone", "table"),
          description="angle-of-attack aerodynamics for the force_direction IMU law"),
    Field("nose_radius_over_diameter", "dimensionless", 0.0, 100.0, required=False,
          open_minimum=True, description="R_n / D, with aero_model = sphere_cone"),
    Field("forebody_half_angle", "angle", 0.0, 1.5707963267948966, required=False,
          open_minimum=True, description="the cone's half-angle (omit: a spherical cap)"),
    Field("cp_max", "dimensionless", 0.0, 2.5, required=False, default=1.8394,
          open_minimum=True, description="modified-Newtonian stagnation Cp"),
]


def available_vehicles() -> list[str]:
    """Names of the vehicles in ``configs/vehicles``."""
    return sorted(p.stem for p in configs_dir("vehicles").glob("*.toml"))


def load_vehicle(name_or_path: str | Path) -> Vehicle:
    """Load a vehicle by registry name or TOML path.

    Raises
    ------
    ConfigError
        Unknown vehicle, unknown keys, missing units, out-of-range values, or
        both / neither drag forms given.
    """
    text = str(name_or_path)
    if text.endswith(".toml") or os.sep in text:
        path = Path(text)
    else:
        path = configs_dir("vehicles") / f"{text}.toml"
        if not path.is_file():
            raise ConfigError(
                f"unknown vehicle '{text}'; valid: {', '.join(available_vehicles())}"
            )
    context = f"vehicle '{path.stem}' ({path})"
    problems: list[str] = []
    raw = load_toml(path)
    v = parse_table(raw, _FIELDS, context, problems, ignore=("aero_table",))
    _derive_mass_per_area(v, context, problems)
    aero = _aerodynamics(v, raw.get("aero_table"), context, problems)
    if v.get("drag") == "cone" and not problems:
        return replace(_cone_vehicle(path.stem, v, context), force_direction=aero[0],
                       aero_description=aero[1])
    for key in ("cone_half_angle", "cone_from_mach"):
        if v.get(key) is not None and v.get("drag") != "cone":
            problems.append(f"{context}: {key}_* needs drag = \"cone\"")
    const = v.get("m_over_cda") is not None
    table = v.get("cd_mach_table") is not None or v.get("mass_over_area") is not None
    if not problems:
        if const and table:
            problems.append(f"{context}: give either m_over_cda_* or mass_over_area_* with "
                            "cd_mach_table, not both")
        elif not const and not table:
            problems.append(f"{context}: missing drag: give m_over_cda_<unit> or "
                            "mass_over_area_<unit> with cd_mach_table")
        elif table and (v.get("cd_mach_table") is None or v.get("mass_over_area") is None):
            problems.append(f"{context}: cd_mach_table and mass_over_area_<unit> go together")
        elif table:
            mach, cd = v["cd_mach_table"]
            _check_table_start(mach, cd, v["cd_below_table"], context, problems)
            if min(cd) <= 0.0:
                problems.append(f"{context}: cd_mach_table C_D values must be > 0")
    if problems:
        raise ConfigError(problems)
    if const:
        veh = constant_cd_vehicle(v["m_over_cda"], v["lift_to_drag"], path.stem)
        return Vehicle(veh.name, veh.mass_over_area_kg_m2, veh.cd_mach, veh.cd_values,
                       veh.lift_to_drag, v["description"], aero[0], aero[1])
    mach, cd = _held_below(*v["cd_mach_table"])
    return Vehicle(path.stem, v["mass_over_area"], mach, cd,
                   v["lift_to_drag"], v["description"], aero[0], aero[1])


def _derive_mass_per_area(v: dict, context: str, problems: list[str]) -> None:
    """m/A (with a table) or m/(C_D A) (with ``drag_coefficient``) from mass and area."""
    mass, diameter, area = v.get("mass"), v.get("diameter"), v.get("reference_area")
    cd = v.get("drag_coefficient")
    if mass is None:
        for key, given in (("diameter", diameter), ("reference_area", area),
                           ("drag_coefficient", cd)):
            if given is not None:
                problems.append(f"{context}: {key} goes with mass_<unit> (m/A is derived "
                                "from them)")
        return
    if (diameter is None) == (area is None):
        problems.append(f"{context}: mass_<unit> needs exactly one of diameter_<unit> or "
                        "reference_area_<unit>")
        return
    for key in ("m_over_cda", "mass_over_area"):
        if v.get(key) is not None:
            problems.append(f"{context}: give mass_<unit> with an area, or {key}_<unit>, "
                            "not both")
            return
    a = area if area is not None else math.pi * diameter * diameter / 4.0
    if cd is not None:
        if v.get("cd_mach_table") is not None:
            problems.append(f"{context}: give drag_coefficient or cd_mach_table, not both")
            return
        v["m_over_cda"] = mass / (cd * a)
    elif v.get("cd_mach_table") is None:
        problems.append(f"{context}: mass_<unit> with an area needs cd_mach_table (C_D(Mach)) "
                        "or drag_coefficient (constant C_D)")
    else:
        v["mass_over_area"] = mass / a


def _check_table_start(mach: tuple[float, ...], cd: tuple[float, ...], below: str,
                       context: str, problems: list[str]) -> None:
    """A table starting above Mach 0 needs ``cd_below_table = "hold"`` (module docstring)."""
    if mach[0] < 0.0:
        problems.append(f"{context}: cd_mach_table starts at Mach {mach[0]:g}; Mach is >= 0")
    elif mach[0] > 0.0 and below != "hold":
        problems.append(
            f"{context}: cd_mach_table starts at Mach {mach[0]:g}, and every run slows below "
            f"it after the deploy; start it at Mach 0, or set cd_below_table = \"hold\" to "
            f"keep C_D = {cd[0]:g} below Mach {mach[0]:g}")


def _held_below(mach: tuple[float, ...], cd: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """The table with a Mach 0 row holding its first C_D, when it starts above 0."""
    m, c = np.array(mach, dtype=float), np.array(cd, dtype=float)
    if m[0] > 0.0:
        m, c = np.concatenate([[0.0], m]), np.concatenate([[c[0]], c])
    return m, c


def _aerodynamics(v: dict, table: object, context: str, problems: list[str]
                  ) -> tuple[tuple[float, ...] | None, str]:
    """(force-direction table, description) of the vehicle's aerodynamics, if declared."""
    from sim.physics.aerodynamics import (
        FORCE_TABLE_ROWS,
        FORCE_TABLE_STEP_DEG,
        force_direction_table,
        sphere_cone_coefficients,
    )

    model = v.get("aero_model", "")
    n0 = len(problems)
    if model != "sphere_cone":
        for key in ("nose_radius_over_diameter", "forebody_half_angle"):
            if v.get(key) is not None:
                problems.append(f"{context}: {key} needs aero_model = \"sphere_cone\"")
    if model != "table" and table is not None:
        problems.append(f"{context}: aero_table needs aero_model = \"table\"")
    if model == "sphere_cone":
        rn = v.get("nose_radius_over_diameter")
        half = v.get("forebody_half_angle")
        if rn is None:
            problems.append(f"{context}: aero_model = \"sphere_cone\" needs "
                            "nose_radius_over_diameter")
        elif half is None and rn < 0.5:
            problems.append(f"{context}: a spherical cap (no forebody_half_angle_*) needs "
                            f"nose_radius_over_diameter >= 0.5, not {rn:g}")
        if len(problems) > n0:
            return None, ""
        cp = float(v["cp_max"])

        def coeffs(a: float) -> tuple[float, float]:
            return sphere_cone_coefficients(a, rn, half, cp)

        shape = (f"spherical cap R_n/D = {rn:g}" if half is None else
                 f"{np.degrees(half):g} deg sphere-cone R_n/D = {rn:g}")
        return (force_direction_table(lambda a: coeffs(a)[0], lambda a: coeffs(a)[1]),
                f"{shape}, modified Newtonian (Cp_max {cp:g})")
    if model == "table":
        ok = (isinstance(table, list) and len(table) >= 2 and all(
            isinstance(r, list) and len(r) == 3 and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x)
                for x in r) for r in table))
        if not ok:
            problems.append(f"{context}: aero_model = \"table\" needs aero_table = "
                            "[[alpha_deg, C_A, C_N], ...], at least two rows of finite numbers")
            return None, ""
        rows = np.array(table, dtype=float)
        if rows[0, 0] != 0.0:
            problems.append(f"{context}: aero_table must start at alpha = 0 deg")
        if np.any(np.diff(rows[:, 0]) <= 0.0):
            problems.append(f"{context}: aero_table alphas must be strictly increasing")
        if np.any(rows[:, 1] <= 0.0):
            problems.append(f"{context}: aero_table C_A values must be > 0")
        if len(problems) > n0:
            return None, ""
        alpha = np.radians(rows[:, 0])
        # the drag, along the wind axis, at every row and at every angle the IMU's
        # reading table samples (beyond the last row its coefficients hold): a drag that
        # vanishes divides by zero, one that goes negative reads a peak that never was
        at = np.unique(np.concatenate([alpha, np.minimum(np.radians(
            np.arange(FORCE_TABLE_ROWS) * FORCE_TABLE_STEP_DEG), alpha[-1])]))
        ca, cn = np.interp(at, alpha, rows[:, 1]), np.interp(at, alpha, rows[:, 2])
        drag = ca * np.cos(at) + cn * np.sin(at)
        # "vanishes" up to rounding: cos 45 - sin 45 is +1.1e-16 in doubles
        gone = drag <= 1e-9 * (np.abs(ca) + np.abs(cn))
        if np.any(gone):
            k = int(np.argmax(gone))  # the first angle where it fails
            top = (FORCE_TABLE_ROWS - 1) * FORCE_TABLE_STEP_DEG
            problems.append(
                f"{context}: aero_table's drag along the wind axis, C_A cos(alpha) + C_N "
                f"sin(alpha), is {drag[k]:.4g} at alpha = {np.degrees(at[k]):.4g} deg; it "
                f"must be > 0 at every angle flown (0 to {top:g} deg, the last row holding "
                "beyond the table)")
            return None, ""

        def interp(col: int) -> Callable[[float], float]:
            return lambda a: float(np.interp(a, alpha, rows[:, col]))

        return force_direction_table(interp(1), interp(2), float(alpha[-1])), (
            f"C_A, C_N table to {rows[-1, 0]:g} deg")
    return None, ""


def _cone_vehicle(name: str, v: dict, context: str) -> Vehicle:
    """A vehicle whose C_D above ``cone_from_mach`` is the sharp cone's (module docstring)."""
    from sim.gas.cone import attachment_mach, cone_drag_table

    problems: list[str] = []
    for key in ("cone_half_angle", "cone_from_mach", "mass_over_area", "cd_mach_table"):
        if v.get(key) is None:
            problems.append(f"{context}: drag = \"cone\" needs {key}"
                            + ("" if key == "cd_mach_table" else "_<unit>")
                            + (" (the rows below cone_from_mach)" if key == "cd_mach_table"
                               else ""))
    if v.get("m_over_cda") is not None:
        problems.append(f"{context}: drag = \"cone\" takes mass_over_area_*, not m_over_cda_*")
    if problems:
        raise ConfigError(problems)
    theta = float(v["cone_half_angle"])
    gamma = float(v["cone_gamma"])
    start = float(v["cone_from_mach"])
    stop = float(v["cone_to_mach"])
    m_att = attachment_mach(theta, gamma)
    if start < m_att:
        problems.append(f"{context}: cone_from_mach = {start:g} is below Mach {m_att:.4f}, "
                        f"where the shock on a {np.degrees(theta):g} deg cone (gamma "
                        f"{gamma:g}) detaches")
    if stop <= start:
        problems.append(f"{context}: cone_to_mach = {stop:g} must exceed cone_from_mach")
    _check_table_start(*v["cd_mach_table"], v["cd_below_table"], context, problems)
    mach, cd = _held_below(*v["cd_mach_table"])
    # the file's rows run from Mach 0 to below cone_from_mach; the cone's first row, at
    # cone_from_mach, closes the gap (linear between them)
    low = mach < start
    if np.any(~low):
        problems.append(f"{context}: cd_mach_table rows above cone_from_mach = {start:g} "
                        "would be replaced by the cone's: remove them")
    if problems:
        raise ConfigError(problems)
    cone_mach, cone_cd = cone_drag_table(theta, gamma, start, stop)
    return Vehicle(name, v["mass_over_area"], np.concatenate([mach[low], cone_mach]),
                   np.concatenate([cd[low], cone_cd]), v["lift_to_drag"],
                   v["description"] or f"sharp cone {np.degrees(theta):g} deg")


def vehicle_schema() -> list[Field]:
    """The keys of a vehicle file (``aero_table`` aside: rows ``[alpha_deg, C_A, C_N]``),
    for the configs reference (``docs/configs.md``)."""
    return list(_FIELDS)

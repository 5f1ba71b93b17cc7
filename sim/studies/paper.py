"""The second note reproduced: Tables 1 and 2, Eq 7, Figs 1 and 2.

Conditions of Table 1 are those of docs/reference.md section 4: planar point mass
over a spherical non-rotating Mars (R = 11.1e6 ft), constant gravity,
m/(C_D A) = 0.2 slug/ft^2, constant C_D, V_E = 25,000 ft/s at h0 = 1.089e6 ft,
Kaplan's two-layer atmospheres, trigger on D/m at 12% of the peak after the
peak.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim.files import save_figure_atomic
from sim.physics import allen_eggers
from sim.physics.atmosphere import Atmosphere, load_atmosphere
from sim.physics.entry import EntryCase
from sim.physics.heating import (
    HEATING_EXPONENTS,
    HeatingReference,
    equal_heating_density,
    hyperflo_reference,
    max_deployment_velocity,
)
from sim.physics.trajectory import TrajectoryEvents, find_events, integrate_fixed
from sim.physics.vehicle import constant_cd_vehicle
from sim.units import FT_M, G0_MPS2, LBF_FT2_PA, SLUG_FT2_KG_M2, SLUG_FT3_KG_M3

#: Table 1's cases (atmosphere, entry angle in degrees).
TABLE1_CASES: tuple[tuple[str, float], ...] = (
    ("G", -90.0), ("G", -40.0), ("G", -20.0), ("H", -90.0),
    ("I", -90.0), ("J", -90.0), ("J", -60.0), ("J", -40.0),
)
KAPLAN_ATMOSPHERES = ("G", "H", "I", "J")
PAPER_ENTRY_VELOCITY_MPS = 25_000.0 * FT_M
PAPER_ENTRY_ALTITUDE_M = 1.089e6 * FT_M
PAPER_M_OVER_CDA_KG_M2 = 0.2 * SLUG_FT2_KG_M2
PAPER_RATIO = 0.12
PAPER_SAMPLE_RATE_HZ = 100.0
#: Integration step for Table 1: the 100 Hz sample period; the continuous
#: crossing agrees with DOP853 at rtol 1e-12 to ~1e-11 (tests/acceptance).
PAPER_DT_S = 0.01


def table2() -> list[dict[str, object]]:
    """Table 2's derived columns from the two-layer model next to the printed ones.

    Returns
    -------
    list of dict
        Per atmosphere: ``atmosphere``, ``beta_per_ft``,
        ``surface_density_slug_ft3``, ``artificial_surface_density_slug_ft3``,
        each also with ``_printed`` and ``_rel_error`` (model/printed - 1).
    """
    rows: list[dict[str, object]] = []
    for name in KAPLAN_ATMOSPHERES:
        atm = load_atmosphere(name)
        m = atm.model
        row: dict[str, object] = {"atmosphere": name}
        computed = {
            "beta_per_ft": m.beta_per_m * FT_M,
            "surface_density_slug_ft3": m.surface_density_kg_m3 / SLUG_FT3_KG_M3,
            "artificial_surface_density_slug_ft3": m.reference_density_kg_m3 / SLUG_FT3_KG_M3,
        }
        for key, value in computed.items():
            printed = atm.printed.get(key, math.nan)
            row[key] = value
            row[key + "_printed"] = printed
            row[key + "_rel_error"] = value / printed - 1.0
        row["tropopause_altitude_ft"] = m.tropopause_altitude_m / FT_M
        row["gamma"] = m.gamma
        rows.append(row)
    return rows


def paper_case(
    atmosphere: Atmosphere | str,
    entry_angle_deg: float,
    gravity_model: str = "constant",
    flat_planet: bool = False,
) -> EntryCase:
    """A Table 1 entry case (docs/reference.md section 4)."""
    atm = load_atmosphere(atmosphere) if isinstance(atmosphere, str) else atmosphere
    return EntryCase(
        atmosphere=atm,
        vehicle=constant_cd_vehicle(PAPER_M_OVER_CDA_KG_M2, name="paper_capsule"),
        entry_velocity_mps=PAPER_ENTRY_VELOCITY_MPS,
        entry_flight_path_angle_rad=math.radians(entry_angle_deg),
        entry_altitude_m=PAPER_ENTRY_ALTITUDE_M,
        gravity_model=gravity_model,
        flat_planet=flat_planet,
    )


def run_case(case: EntryCase, heating: HeatingReference | None = None,
             dt_s: float = PAPER_DT_S, ratio: float = PAPER_RATIO) -> TrajectoryEvents:
    """Integrate a case to the post-peak crossing and return its events."""
    params, tables = case.plant()
    traj = integrate_fixed(params, tables, case.initial_state(), dt_s, max_time_s=3600.0,
                           stop_altitude_m=case.floor_altitude_m, stop_after_ratio=0.5 * ratio,
                           ceiling_altitude_m=case.atmosphere.max_altitude_m)
    return find_events(traj, params, tables, ratio, PAPER_SAMPLE_RATE_HZ, heating)


#: Table 1 as printed in the note (velocity fps, altitude ft at 12% of peak, after it),
#: by (atmosphere, entry angle deg). Shown beside the computed rows, never fitted to:
#: docs/validation.md gives the reason for each difference.
TABLE1_PRINTED = {("G", -90.0): (3750.0, 37000.0), ("G", -40.0): (3150.0, 51000.0),
                  ("G", -20.0): (1320.0, 81000.0), ("H", -90.0): (2800.0, 30000.0),
                  ("I", -90.0): (2450.0, 38000.0), ("J", -90.0): (2250.0, 62000.0),
                  ("J", -60.0): (2430.0, 69000.0), ("J", -40.0): (2440.0, 81000.0)}


@dataclass(frozen=True)
class Table1Row:
    """One computed Table 1 row and the physics around it."""

    atmosphere: str
    entry_angle_deg: float
    events: TrajectoryEvents
    tropopause_altitude_m: float
    velocity_flat_no_gravity_mps: float
    velocity_flat_mps: float
    velocity_allen_eggers_mps: float

    def as_dict(self) -> dict[str, object]:
        """JSON form (paper units; the interface keys first, then the extras)."""
        ev = self.events
        c, s = ev.crossing, ev.crossing_sampled
        if c is None or s is None:  # pragma: no cover - every paper case crosses
            raise RuntimeError(f"{self.atmosphere} {self.entry_angle_deg}: no crossing")
        return {
            "atmosphere": self.atmosphere,
            "entry_angle_deg": self.entry_angle_deg,
            "velocity_fps": c.velocity_mps / FT_M,
            "altitude_ft": c.altitude_m / FT_M,
            "velocity_fps_printed": TABLE1_PRINTED.get(
                (self.atmosphere, float(self.entry_angle_deg)), (None, None))[0],
            "altitude_ft_printed": TABLE1_PRINTED.get(
                (self.atmosphere, float(self.entry_angle_deg)), (None, None))[1],
            "velocity_fps_sampled": s.velocity_mps / FT_M,
            "altitude_ft_sampled": s.altitude_m / FT_M,
            "peak_decel_g": ev.peak.sensed_decel_mps2 / G0_MPS2,
            "mach": c.mach,
            "time_s": c.time_s,
            "tick_sampled": s.tick,
            "peak_time_s": ev.peak.time_s,
            "peak_altitude_ft": ev.peak.altitude_m / FT_M,
            "tropopause_altitude_ft": self.tropopause_altitude_m / FT_M,
            "deploy_in_troposphere": c.altitude_m < self.tropopause_altitude_m,
            "peak_in_troposphere": ev.peak.altitude_m < self.tropopause_altitude_m,
            "flight_path_angle_deg": math.degrees(c.flight_path_angle_rad),
            "dynamic_pressure_psf": c.dynamic_pressure_pa / LBF_FT2_PA,
            "heating_ratio_n3": c.heating_ratio_n3,
            "heating_ratio_n3_5": c.heating_ratio_n3_5,
            "velocity_fps_flat_no_gravity": self.velocity_flat_no_gravity_mps / FT_M,
            "velocity_fps_flat_planet": self.velocity_flat_mps / FT_M,
            "velocity_fps_allen_eggers": self.velocity_allen_eggers_mps / FT_M,
        }


def table1(cases: tuple[tuple[str, float], ...] = TABLE1_CASES) -> list[Table1Row]:
    """Compute Table 1: the 12%-after-peak point of each case.

    Each row also carries the same case on a flat planet with gravity and on a
    flat planet without gravity (the closed forms' assumptions, in the real
    two-layer atmosphere), so that curvature (full - flat) and gravity (flat -
    flat without gravity) can be told apart, and the Allen-Eggers value
    0.097340 V_E that an exponential atmosphere would give.
    """
    heating = hyperflo_reference()
    post_root = allen_eggers.velocity_ratios(PAPER_RATIO).post_peak
    rows = []
    for name, angle in cases:
        atm = load_atmosphere(name)
        main = run_case(paper_case(atm, angle), heating)
        no_g = run_case(paper_case(atm, angle, gravity_model="none", flat_planet=True))
        flat = run_case(paper_case(atm, angle, flat_planet=True))
        rows.append(Table1Row(
            atmosphere=name,
            entry_angle_deg=angle,
            events=main,
            tropopause_altitude_m=atm.model.tropopause_altitude_m,
            velocity_flat_no_gravity_mps=_crossing_velocity(no_g),
            velocity_flat_mps=_crossing_velocity(flat),
            velocity_allen_eggers_mps=post_root * PAPER_ENTRY_VELOCITY_MPS,
        ))
    return rows


def _crossing_velocity(ev: TrajectoryEvents) -> float:
    return ev.crossing.velocity_mps if ev.crossing is not None else math.nan


def eq7(ratio: float, entry_velocity_fps: float | None = None) -> dict[str, float]:
    """Both roots of Eq 7 for a deceleration ratio, and the velocities if V_E is given."""
    roots = allen_eggers.velocity_ratios(ratio)
    out = {"ratio": ratio, "post_peak": roots.post_peak, "pre_peak": roots.pre_peak}
    if entry_velocity_fps is not None:
        out["entry_velocity_fps"] = entry_velocity_fps
        out["post_peak_velocity_fps"] = roots.post_peak * entry_velocity_fps
        out["pre_peak_velocity_fps"] = roots.pre_peak * entry_velocity_fps
    return out


# ---------------------------------------------------------------- figures

#: Range of beta for the figures, 1/ft (Kaplan's models span 2.5e-5 to 4.5e-5).
FIG_BETA_PER_FT = (2.0e-5, 2.5e-5, 3.0e-5, 3.5e-5, 4.0e-5, 4.5e-5, 5.0e-5)


def fig2_data(betas_per_ft: np.ndarray | None = None,
              entry_angle_deg: float = -90.0) -> dict[str, np.ndarray]:
    """Maximum deployment velocity against beta for n = 3.0 and 3.5 (Fig 2), ft/s."""
    heating = hyperflo_reference()
    betas = np.linspace(1.5e-5, 5.5e-5, 81) if betas_per_ft is None else np.asarray(betas_per_ft)
    out: dict[str, np.ndarray] = {"beta_per_ft": betas}
    for n in HEATING_EXPONENTS:
        out[f"n{n:g}"] = np.array([
            max_deployment_velocity(b / FT_M, PAPER_M_OVER_CDA_KG_M2, PAPER_ENTRY_VELOCITY_MPS,
                                    math.radians(entry_angle_deg), n, heating) / FT_M
            for b in betas
        ])
    return out


def fig1_figure() -> Any:
    """Fig 1: Eq 3 density-velocity paths with the equal-heating lines (a Figure; its
    legend outside the axes, so no curve runs under it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    heating = hyperflo_reference()
    v = np.linspace(200.0, 25_000.0, 600) * FT_M
    fig, ax = plt.subplots(figsize=(9.5, 5.5), layout="constrained")
    for b in FIG_BETA_PER_FT:
        rho = [allen_eggers.density_from_velocity(x, PAPER_ENTRY_VELOCITY_MPS, b / FT_M,
                                                  PAPER_M_OVER_CDA_KG_M2, -math.pi / 2)
               for x in v]
        ax.plot(v / FT_M, np.array(rho) / SLUG_FT3_KG_M3, lw=1.2,
                label=f"β = {b * 1e5:.1f}e-5 /ft")
    for n, style in zip(HEATING_EXPONENTS, ("--", ":"), strict=True):
        rho_line = [equal_heating_density(x, n, heating) for x in v]
        ax.plot(v / FT_M, np.array(rho_line) / SLUG_FT3_KG_M3, "k" + style, lw=1.5,
                label=f"equal heating, n = {n:g}")
    ax.plot([heating.velocity_mps / FT_M], [heating.density_kg_m3 / SLUG_FT3_KG_M3], "r*",
            ms=14, label="Hyperflo: Mach 4, 120,000 ft (Earth)")
    ax.set_yscale("log")
    ax.set_xlim(0, 25_000)
    ax.set_ylim(1e-7, 1e-3)
    ax.set_xlabel("velocity V, ft/s")
    ax.set_ylabel("density ρ, slug/ft³")
    ax.set_title("Fig 1: density–velocity paths (Eq 3), θ_E = −90°, m/(C_D A) = 0.2 slug/ft²,"
                 "\nV_E = 25,000 ft/s, with lines of equal parachute heating (Eq 4)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    return fig


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        save_figure_atomic(fig, path)
    finally:
        plt.close(fig)
    return path


def write_fig1(out_dir: Path) -> Path:
    """Fig 1 (:func:`fig1_figure`) as ``fig1_density_velocity.png``; returns its path."""
    return _save(fig1_figure(), out_dir / "fig1_density_velocity.png")


def fig2_figure() -> Any:
    """Fig 2: maximum deployment velocity against beta, each Kaplan atmosphere's range
    between the two heating exponents marked and named in the legend (a Figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = fig2_data()
    fig, ax = plt.subplots(figsize=(7.0, 5.0), layout="constrained")
    for n, style in zip(HEATING_EXPONENTS, ("-", "--"), strict=True):
        ax.plot(data["beta_per_ft"] * 1e5, data[f"n{n:g}"], "k" + style, label=f"n = {n:g}")
    marks = fig2_data(np.array([load_atmosphere(a).model.beta_per_m * FT_M
                                for a in KAPLAN_ATMOSPHERES]))
    for i, name in enumerate(KAPLAN_ATMOSPHERES):
        b = marks["beta_per_ft"][i] * 1e5
        ax.plot([b, b], [marks["n3.5"][i], marks["n3"][i]], "b-", lw=3, alpha=0.5,
                label="Kaplan G-J at their β: from n = 3 to n = 3.5" if i == 0 else "_bar")
        ax.annotate(name, (b, marks["n3"][i]), textcoords="offset points", xytext=(4, 4))
    ax.set_xlabel("inverse scale height β, 10⁻⁵ /ft")
    ax.set_ylabel("maximum deployment velocity, ft/s")
    ax.set_title("Fig 2: heating constraint on the maximum deployment velocity\n"
                 "(Eq 3 path at θ_E = −90°, scaled from Hyperflo by Eq 4)", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def write_fig2(out_dir: Path) -> Path:
    """Fig 2 (:func:`fig2_figure`) as ``fig2_max_deployment_velocity.png``; returns its path."""
    return _save(fig2_figure(), out_dir / "fig2_max_deployment_velocity.png")



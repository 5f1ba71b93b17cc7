"""Campaign plots: deploy-quantity histograms, the deploy box, deploy-time scatter."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from sim.campaign.results import DEPLOY_QUANTITIES
from sim.closedloop.scenario import QUALIFICATION_TABLE, Scenario

_LABELS = {"deploy_velocity_mps": "deploy velocity, m/s", "deploy_altitude_m": "deploy altitude, m",
           "deploy_mach": "deploy Mach number (dimensionless)",
           "deploy_dynamic_pressure_pa": "deploy dynamic pressure q, Pa",
           "deploy_heating_ratio": "deploy heating ratio, Eq 4 (dimensionless)"}
#: Each histogram's qualification limits: (Qualification field, label), by results column.
_HIST_LIMITS: dict[str, list[tuple[str, str]]] = {}
for _lim in QUALIFICATION_TABLE:
    _HIST_LIMITS.setdefault(f"deploy_{_lim.quantity}", []).append((_lim.field, _lim.label))


def _columns(table: Any) -> dict[str, np.ndarray]:
    cols = {q: np.asarray(table.column(q).to_numpy(zero_copy_only=False), float)
            for q in (*DEPLOY_QUANTITIES, "deploy_time_s", "true_peak_time_s")}
    cols["atmosphere"] = np.asarray(table.column("atmosphere").to_pylist(), object)
    cols["success"] = np.asarray(table.column("success").to_numpy(zero_copy_only=False), bool)
    cols["deploy_reason"] = (np.asarray(table.column("deploy_reason").to_pylist(), object)
                             if "deploy_reason" in table.column_names
                             else np.full(table.num_rows, "ratio", dtype=object))
    return cols


#: How the deploy-box figure marks a deploy by its reason (marker, size, legend text):
#: a backup's deploy is not the ratio's, and a reader must see which is which.
REASON_MARKERS = {"ratio": (".", 3, "ratio deploys"),
                  "backup_timer": ("x", 5, "backup-timer deploys"),
                  "backup_velocity": ("+", 5, "sensed-velocity backup deploys"),
                  "arm_timeout": ("^", 5, "arm-timeout deploys"),
                  "forced": ("s", 4, "forced deploys")}


def inside_lines(lines: dict[str, np.ndarray], h: np.ndarray, velocity: np.ndarray,
                 altitude: np.ndarray, floor_m: float) -> np.ndarray:
    """Which deploys (m/s, m) lie inside the region :func:`box_lines` bounds at altitude
    grid ``h``: above the floor, at or below every velocity ceiling and at or above the
    inflation floor's line (a relative 1e-9 for the lines' own rounding)."""
    ceiling = np.interp(altitude, h, np.minimum.reduce([lines["q"], lines["mach"],
                                                         lines["heating"]]))
    q_floor = np.interp(altitude, h, lines["q_floor"])
    return ((altitude >= floor_m) & (velocity <= ceiling * (1 + 1e-9))
            & (velocity >= q_floor * (1 - 1e-9)))


def run_groups(table: Any, sweep_columns: tuple[str, ...] | list[str] = ()
               ) -> list[tuple[str, np.ndarray]]:
    """The groups the plots colour: each sweep point (in grid order), else each
    atmosphere; (label, mask) pairs."""
    if sweep_columns:
        keys = list(zip(*(table.column(c).to_pylist() for c in sweep_columns), strict=True))
        out = []
        for k in dict.fromkeys(keys):
            label = ", ".join(f"{c} = {v:g}" if isinstance(v, float) else f"{c} = {v}"
                              for c, v in zip(sweep_columns, k, strict=True))
            out.append((label, np.array([x == k for x in keys], dtype=bool)))
        return out
    atm = np.asarray(table.column("atmosphere").to_pylist(), object)
    return [(f"atmosphere {a}", atm == a) for a in sorted(set(atm.tolist()))]


def _colours(n: int) -> list[Any]:
    import matplotlib.pyplot as plt

    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    if n <= len(cycle):
        return cycle[:n]
    return [plt.get_cmap("viridis")(x) for x in np.linspace(0.0, 0.95, n)]


def histogram_figure(table: Any, baseline: Scenario,
                     sweep_columns: tuple[str, ...] | list[str] = ()) -> Any:
    """Deploy-quantity histograms, one colour per group, the box's limits drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = _columns(table)
    groups = run_groups(table, sweep_columns)
    colours = _colours(len(groups))
    qual = baseline.qualification
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5), layout="constrained")
    for ax, q in zip(axes.flat, DEPLOY_QUANTITIES, strict=False):
        finite = c[q][np.isfinite(c[q])]
        bins = np.histogram_bin_edges(finite, bins=40) if finite.size else 10
        for (label, mask), colour in zip(groups, colours, strict=True):
            x = c[q][mask & np.isfinite(c[q])]
            ax.hist(x, bins=bins, histtype="step", label=label, color=colour)
        for field, text in _HIST_LIMITS.get(q, ()):
            limit = getattr(qual, field)
            if limit > 0.0 or field.startswith("max"):
                ax.axvline(limit, color="k", ls="-." if field.startswith("min_dyn") else "--",
                           lw=1.0, label=f"{text} {limit:,.6g}")
        ax.set_xlabel(_LABELS[q])
        ax.set_ylabel("runs per bin")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6)
    axes.flat[-1].axis("off")
    fig.suptitle(f"deploy conditions of {len(c['success'])} runs, scenario {baseline.name} "
                 f"(vehicle {baseline.case.vehicle.name}); black lines: the [qualification] limits",
                 fontsize=10)
    return fig


def box_lines(atmosphere: str, qual: Any, h: np.ndarray) -> dict[str, np.ndarray]:
    """The box's velocity limits against altitude ``h`` (m) in an atmosphere, m/s:
    ``q`` (V = sqrt(2 q_max / rho)), ``mach`` (M_max a), ``heating`` (Eq 4 ratio =
    limit), ``q_floor`` (sqrt(2 q_min / rho))."""
    from sim.physics.atmosphere import load_atmosphere
    from sim.physics.heating import hyperflo_reference

    atm = load_atmosphere(atmosphere)
    heat_ref = hyperflo_reference()
    rho = np.array([atm.state(x)[0] for x in h])
    sound = np.array([atm.state(x)[3] for x in h])
    # heating ratio (rho/rho_ref)^0.5 (V/V_ref)^n = limit  ->  V on the line
    v_heat = heat_ref.velocity_mps * (qual.max_heating_ratio / np.sqrt(
        rho / heat_ref.density_kg_m3)) ** (1.0 / qual.heating_exponent)
    return {"q": np.sqrt(2 * qual.max_dynamic_pressure_pa / rho), "mach": qual.max_mach * sound,
            "heating": v_heat, "q_floor": np.sqrt(2 * qual.min_dynamic_pressure_pa / rho)}


def deploy_box_figure(table: Any, baseline: Scenario,
                      sweep_columns: tuple[str, ...] | list[str] = ()) -> Any:
    """Deploy points in (V, h), one colour per group, over the qualification box: one
    panel per atmosphere (the box's lines depend on it), each limit a labelled black
    line (a style per limit), the region inside every limit shaded where every passing
    deploy of the panel lies in it, each deploy marked by its reason
    (:data:`REASON_MARKERS`: a backup-timer or arm-timeout deploy stands out)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = _columns(table)
    groups = run_groups(table, sweep_columns)
    colours = _colours(len(groups))
    qual = baseline.qualification
    atms = sorted(set(c["atmosphere"].tolist()))
    n = len(atms)
    cols = min(n, 2)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(9 if n == 1 else 7.5 * cols, 6.5 * rows),
                             layout="constrained", squeeze=False, sharex=True, sharey=True)
    finite_h = np.isfinite(c["deploy_altitude_m"])
    hmax = max(float(np.nanmax(c["deploy_altitude_m"])) if finite_h.any() else 40e3,
               qual.min_altitude_m) * 1.3
    h = np.linspace(max(qual.min_altitude_m * 0.5, 1.0), hmax, 200)
    styles = {"q": ("-", f"q = {qual.max_dynamic_pressure_pa:,.6g} Pa"),
              "mach": ("--", f"Mach {qual.max_mach:g}"),
              "heating": (":", f"heating ratio {qual.max_heating_ratio:g} (Eq 4, n = "
                               f"{qual.heating_exponent:g})"),
              "q_floor": ("-.", f"inflation floor q = {qual.min_dynamic_pressure_pa:,.6g} Pa")}
    v = c["deploy_velocity_mps"]
    vmax = max(float(np.nanmax(v)) * 1.5, 1.0) if np.isfinite(v).any() else None
    for ax, a in zip(axes.flat, atms, strict=False):
        lines = box_lines(a, qual, h)
        for key, (style, text) in styles.items():
            if key == "q_floor" and qual.min_dynamic_pressure_pa <= 0.0:
                continue
            off = vmax is not None and float(np.min(lines[key])) > vmax
            ax.plot(lines[key], h, style, lw=1.0, color="k",
                    label=text + (" (right of the plot)" if off else ""))
        ceiling = np.minimum.reduce([lines["q"], lines["mach"], lines["heating"]])
        inside = (h >= qual.min_altitude_m) & (ceiling > lines["q_floor"])
        here = c["atmosphere"] == a
        # the lines are the undispersed atmosphere's: shade their region only if every
        # passing deploy of this panel lies in it, so no passing deploy sits outside a
        # region the figure calls inside
        passing = here & c["success"] & np.isfinite(v)
        if inside_lines(lines, h, v[passing], c["deploy_altitude_m"][passing],
                        qual.min_altitude_m).all():
            ax.fill_betweenx(h, lines["q_floor"], ceiling, where=inside, color="0.8",
                             alpha=0.6, lw=0, label="inside every limit")
        else:
            ax.plot([], [], " ", label=f"no region shaded: the lines are atmosphere {a} "
                    "undispersed, and passing deploys of its dispersed runs lie outside them")
        ax.axhline(qual.min_altitude_m, color="k", lw=1.2,
                   label=f"altitude floor {qual.min_altitude_m / 1000:g} km")
        for (label, mask), colour in zip(groups, colours, strict=True):
            for reason, (marker, size, what) in REASON_MARKERS.items():
                m = mask & here & (c["deploy_reason"] == reason)
                if m.any():
                    ax.plot(v[m], c["deploy_altitude_m"][m], marker, ms=size, color=colour,
                            label=f"{'deploys' if reason == 'ratio' else what}, {label} "
                                  f"({int(m.sum())} runs)")
        ax.set_xlabel("deploy velocity, m/s")
        ax.set_ylabel("deploy altitude, m")
        ax.set_title(f"atmosphere {a}", fontsize=9)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0) if n == 1
                  else (0.0, -0.12))
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    if vmax is not None:
        axes.flat[0].set_xlim(0.0, vmax)
    axes.flat[0].set_ylim(0.0, hmax)
    fig.suptitle(f"deploy points and the qualification box, scenario {baseline.name} "
                 f"(vehicle {baseline.case.vehicle.name})", fontsize=10)
    return fig


def deploy_times_figure(table: Any, sweep_columns: tuple[str, ...] | list[str] = ()) -> Any:
    """Deploy time after the true peak against the peak's time, one colour per group."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = _columns(table)
    groups = run_groups(table, sweep_columns)
    fig, ax = plt.subplots(figsize=(8, 5), layout="constrained")
    for (label, mask), colour in zip(groups, _colours(len(groups)), strict=True):
        ax.plot(c["true_peak_time_s"][mask], c["deploy_time_s"][mask] - c["true_peak_time_s"][mask],
                ".", ms=2, color=colour, label=label)
    ax.set_xlabel("time of the true peak deceleration, s")
    ax.set_ylabel("deploy time after the peak, s")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    return fig


def write_plots(table: Any, baseline: Scenario, out_dir: Path,
                sweep_columns: tuple[str, ...] | list[str] = ()) -> list[str]:
    """Write the campaign's PNGs into ``out_dir`` (histograms, deploy box, deploy
    times; coloured by sweep point, else by atmosphere); returns their paths."""
    import matplotlib.pyplot as plt

    from sim.files import save_figure_atomic

    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[str] = []
    for name, fig in (("deploy_histograms.png", histogram_figure(table, baseline,
                                                                 sweep_columns)),
                      ("deploy_box.png", deploy_box_figure(table, baseline, sweep_columns)),
                      ("deploy_times.png", deploy_times_figure(table, sweep_columns))):
        p = out_dir / name
        try:
            save_figure_atomic(fig, p)
        finally:
            plt.close(fig)
        written.append(str(p))
    return written


__all__ = ["REASON_MARKERS", "box_lines", "deploy_box_figure", "deploy_times_figure",
           "histogram_figure", "inside_lines", "run_groups", "write_plots"]

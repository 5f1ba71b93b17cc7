"""Campaign plots: deploy-quantity histograms, the deploy box, deploy-time scatter."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sim.campaign.results import DEPLOY_QUANTITIES
from sim.closedloop.scenario import Scenario

_LABELS = {"deploy_velocity_mps": "deploy velocity, m/s", "deploy_altitude_m": "deploy altitude, m",
           "deploy_mach": "deploy Mach", "deploy_dynamic_pressure_pa": "deploy q, Pa",
           "deploy_heating_ratio": "heating ratio (Eq 4)"}


def _columns(table: Any) -> dict[str, np.ndarray]:
    cols = {q: np.asarray(table.column(q).to_numpy(zero_copy_only=False), float)
            for q in (*DEPLOY_QUANTITIES, "deploy_time_s", "true_peak_time_s")}
    cols["atmosphere"] = np.asarray(table.column("atmosphere").to_pylist(), object)
    cols["success"] = np.asarray(table.column("success").to_numpy(zero_copy_only=False), bool)
    return cols


def write_plots(table: Any, baseline: Scenario, out_dir: Path) -> list[str]:
    """Write the campaign's PNGs into ``out_dir``; returns their paths.

    The deploy box is drawn in (V, h) per atmosphere: the dynamic-pressure
    limit V = sqrt(2 q_max / rho(h)), the Mach limit V = M_max a(h), the
    heating line (Eq 4 ratio = limit) and the minimum altitude.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sim.files import save_figure_atomic
    from sim.physics.atmosphere import load_atmosphere
    from sim.physics.heating import hyperflo_reference

    out_dir.mkdir(parents=True, exist_ok=True)
    c = _columns(table)
    atms = sorted(set(c["atmosphere"].tolist()))
    colours = dict(zip(atms, plt.rcParams["axes.prop_cycle"].by_key()["color"], strict=False))
    written: list[str] = []

    fig, axes = plt.subplots(2, 3, figsize=(12, 7))
    for ax, q in zip(axes.flat, DEPLOY_QUANTITIES, strict=False):
        finite = c[q][np.isfinite(c[q])]
        bins = np.histogram_bin_edges(finite, bins=40) if finite.size else 10
        for a in atms:
            x = c[q][(c["atmosphere"] == a) & np.isfinite(c[q])]
            ax.hist(x, bins=bins, histtype="step", label=a, color=colours[a])
        ax.set_xlabel(_LABELS[q])
        ax.grid(True, alpha=0.3)
    axes.flat[0].legend(title="atmosphere", fontsize=7)
    axes.flat[-1].axis("off")
    fig.suptitle(f"deploy conditions, {len(c['success'])} runs", fontsize=10)
    p = out_dir / "deploy_histograms.png"
    save_figure_atomic(fig, p)
    plt.close(fig)
    written.append(str(p))

    qual = baseline.qualification
    heat_ref = hyperflo_reference()
    fig, ax = plt.subplots(figsize=(8, 6))
    hmax = max(np.nanmax(c["deploy_altitude_m"]) if np.isfinite(c["deploy_altitude_m"]).any()
               else 40e3, qual.min_altitude_m) * 1.3
    h = np.linspace(max(qual.min_altitude_m * 0.5, 1.0), hmax, 200)
    for a in atms:
        m = c["atmosphere"] == a
        ax.plot(c["deploy_velocity_mps"][m], c["deploy_altitude_m"][m], ".", ms=2,
                color=colours[a], label=f"{a} deploys")
        atm = load_atmosphere(a)
        rho = np.array([atm.state(x)[0] for x in h])
        sound = np.array([atm.state(x)[3] for x in h])
        ax.plot(np.sqrt(2 * qual.max_dynamic_pressure_pa / rho), h, "-", lw=0.8,
                color=colours[a])
        ax.plot(qual.max_mach * sound, h, "--", lw=0.8, color=colours[a])
        # heating ratio (rho/rho_ref)^0.5 (V/V_ref)^n = limit  ->  V on the line
        v_heat = heat_ref.velocity_mps * (qual.max_heating_ratio / np.sqrt(
            rho / heat_ref.density_kg_m3)) ** (1.0 / qual.heating_exponent)
        ax.plot(v_heat, h, ":", lw=1.0, color=colours[a])
    ax.axhline(qual.min_altitude_m, color="k", lw=0.8)
    ax.set_xlabel("deploy velocity, m/s")
    ax.set_ylabel("deploy altitude, m")
    ax.set_title("deploy points and the qualification box (solid: q limit, dashed: Mach limit, "
                 "dotted: heating line)", fontsize=8)
    v = c["deploy_velocity_mps"]
    if np.isfinite(v).any():
        ax.set_xlim(0.0, max(np.nanmax(v) * 1.5, 1.0))
    ax.set_ylim(0.0, hmax)
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    p = out_dir / "deploy_box.png"
    save_figure_atomic(fig, p)
    plt.close(fig)
    written.append(str(p))

    fig, ax = plt.subplots(figsize=(8, 5))
    for a in atms:
        m = c["atmosphere"] == a
        ax.plot(c["true_peak_time_s"][m], c["deploy_time_s"][m] - c["true_peak_time_s"][m], ".",
                ms=2, color=colours[a], label=a)
    ax.set_xlabel("time of the true peak deceleration, s")
    ax.set_ylabel("deploy time after the peak, s")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    p = out_dir / "deploy_times.png"
    save_figure_atomic(fig, p)
    plt.close(fig)
    written.append(str(p))
    return written


__all__ = ["write_plots"]

"""A closed-loop run's time history: the export table and the report figure.

:func:`history_table` is the per-tick record ``--history`` writes (CSV or
Parquet, :func:`sim.files.write_table_atomic`); :func:`run_figure` draws it for
a report (``--plot`` of ``chute run`` and ``chute sil``): the deceleration
pulse with the trigger's filtered value, held peak and threshold, then V, h,
Mach and q with the qualification limits, and the trigger's mode. The
deceleration axis is scaled to the entry pulse (the parachute's opening load,
often larger, is clipped and its maximum noted), every drawn series is in a
legend placed outside the data, and the title names the scenario, vehicle,
atmosphere and entry state.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from flightsw.trigger import Mode
from sim.closedloop.flight import RunResult
from sim.closedloop.scenario import QUALIFICATION_TABLE
from sim.files import save_figure_atomic, write_table_atomic

#: The export's columns, in order: (column, history key, factor to the column's unit).
HISTORY_EXPORT = (
    ("time_s", "time_s", 1.0),
    ("velocity_mps", "velocity_mps", 1.0),
    ("altitude_m", "altitude_m", 1.0),
    ("flight_path_angle_deg", "flight_path_angle_rad", 180.0 / math.pi),
    ("mach", "mach", 1.0),
    ("dynamic_pressure_pa", "dynamic_pressure_pa", 1.0),
    ("true_decel_mps2", "true_decel_mps2", 1.0),
    ("sensed_decel_mps2", "reading_mps2", 1.0),
    ("filtered_mps2", "filtered_mps2", 1.0),
    ("peak_mps2", "peak_mps2", 1.0),
    ("threshold_mps2", "threshold_mps2", 1.0),
    ("mode", "mode", 1.0),
)


def history_table(result: RunResult) -> dict[str, Any]:
    """The run's per-tick record as export columns (:data:`HISTORY_EXPORT`, then
    ``mode_name``). ``sensed_decel_mps2`` is the trigger's selected (mid-value)
    reading; the flight-software columns are NaN where the run has none."""
    h = result.history
    if h is None:
        raise ValueError("history_table needs a run flown with history=True")
    cols: dict[str, Any] = {}
    for name, key, factor in HISTORY_EXPORT:
        x = np.asarray(h[key], dtype=float)
        cols[name] = x.astype(np.int64) if name == "mode" else x * factor
    cols["mode_name"] = [Mode(int(m)).name.lower() for m in cols["mode"]]
    return cols


def write_history(result: RunResult, path: Path) -> None:
    """``--history FILE.csv|FILE.parquet``: :func:`history_table`, written atomically."""
    write_table_atomic(path, history_table(result))


def figure_title(result: RunResult) -> str:
    """The scenario, vehicle, atmosphere and entry state of a run, for a title."""
    entry = (f"entry {result.entry_velocity_mps:,.0f} m/s at "
             f"{result.entry_flight_path_angle_deg:.2f} deg from "
             f"{result.entry_altitude_m / 1000:.0f} km")
    over = f"; with {' '.join(result.overrides)}" if result.overrides else ""
    return (f"scenario {result.scenario}: vehicle {result.vehicle}, atmosphere "
            f"{result.atmosphere}, {entry}\nflight software {result.fsw}, seed {result.seed}, "
            f"run {result.run}{over}")


def run_figure(result: RunResult, source: str = "") -> Any:
    """The report figure of a run flown with ``history=True`` (a matplotlib Figure).

    Parameters
    ----------
    result : RunResult
        The run.
    source : str
        Added to the title (``"SIL"`` for a run flown against the flight-computer
        process).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = result.history
    if h is None:
        raise ValueError("run_figure needs a run flown with history=True")
    t = h["time_s"]
    fig = plt.figure(figsize=(11, 10.5), layout="constrained")
    grid = fig.add_gridspec(4, 2, height_ratios=[3.2, 1.6, 1.6, 1.0])
    ax = fig.add_subplot(grid[0, :])
    panels = {name: fig.add_subplot(grid[1 + i // 2, i % 2], sharex=ax)
              for i, name in enumerate(("velocity", "altitude", "mach", "q"))}
    axm = fig.add_subplot(grid[3, :], sharex=ax)
    deploy_t = result.deploy_time_s
    # the y-scale follows the entry pulse: before the deploy, where the canopy's load
    # (often several times the entry peak) is not yet on the vehicle
    pulse = t <= deploy_t if deploy_t is not None else np.ones_like(t, dtype=bool)
    top = 1.15 * max(float(np.nanmax(h["true_decel_mps2"][pulse])), 1e-9)
    ax.plot(t, h["reading_mps2"], ".", ms=1.5, color="0.6", label="sensed (selected reading)")
    ax.plot(t, h["true_decel_mps2"], "k-", lw=0.8, label="true D/m")
    ax.plot(t, h["filtered_mps2"], "b-", lw=1.0, label="filtered")
    ax.plot(t, h["peak_mps2"], "g--", lw=1.0, label="held peak")
    ax.plot(t, h["threshold_mps2"], "r:", lw=1.2, label="deploy threshold")
    later = float(np.nanmax(h["true_decel_mps2"]))
    if later > top:
        # a note, not a series: in the legend, clear of the data
        ax.plot([], [], " ", label=f"(off scale after the deploy: the parachute's load, up "
                f"to {later:,.0f} m/s²)")
    ax.set_ylim(0.0, top)
    ax.set_ylabel("deceleration, m/s²")
    if deploy_t is not None:
        deploy_label = (f"deploy ({result.deploy_reason}) at {deploy_t:.2f} s: V = "
                        f"{result.deploy_velocity_mps:,.0f} m/s, Mach {result.deploy_mach:.2f}, "
                        f"q = {result.deploy_dynamic_pressure_pa:,.0f} Pa")
        for a in (ax, *panels.values(), axm):
            a.axvline(deploy_t, color="r", lw=1.0,
                      label=deploy_label if a is ax else "deploy")
    ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3,
              frameon=False)
    limits = {v["name"]: v["limit"] for v in result.verdicts if v["name"] != "deployed"}

    def box_lines(quantity: str, factor: float) -> tuple[tuple[str, float, str], ...]:
        # the box's limits on this quantity, by their verdict names (the report's keys)
        return tuple((lim.name, factor, lim.label) for lim in QUALIFICATION_TABLE
                     if lim.quantity == quantity)
    series = (("velocity", h["velocity_mps"], "velocity, m/s", "C0", ()),
              ("altitude", h["altitude_m"] / 1000.0, "altitude, km", "C1",
               box_lines("altitude_m", 1e-3)),
              ("mach", h["mach"], "Mach number (dimensionless)", "C2", box_lines("mach", 1.0)),
              ("q", h["dynamic_pressure_pa"], "dynamic pressure q, Pa", "C4",
               box_lines("dynamic_pressure_pa", 1.0)))
    for name, y, label, colour, lims in series:
        a = panels[name]
        a.plot(t, y, "-", color=colour, lw=1.0, label=label.split(",")[0].split(" (")[0])
        for key, factor, text in lims:
            if key in limits:
                a.axhline(limits[key] * factor, color="k", ls="--", lw=0.8,
                          label=f"{text} {limits[key] * factor:,.6g}")
        a.set_ylabel(label)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=6, loc="upper right")
    axm.step(t, h["mode"], where="post", color="C0", label="trigger mode")
    axm.set_yticks([m.value for m in Mode])
    axm.set_yticklabels([m.name.lower() for m in Mode], fontsize=6)
    axm.set_ylabel("mode")
    axm.set_xlabel("time since the entry state, s")
    axm.legend(fontsize=6, loc="upper left")
    for a in (ax, axm):
        a.grid(True, alpha=0.3)
    fig.suptitle(("SIL: " if source else "") + figure_title(result), fontsize=9)
    return fig


def write_run_plot(result: RunResult, path: Path, source: str = "") -> None:
    """``--plot FILE.png``: :func:`run_figure`, written atomically."""
    import matplotlib.pyplot as plt

    fig = run_figure(result, source)
    try:
        save_figure_atomic(fig, path)
    finally:
        plt.close(fig)

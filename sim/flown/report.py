"""``chute flown NAME``: a flown entry flown again, compared, its record through the trigger.

:func:`flown_report` is the whole command behind the CLI: it flies the
reconstruction (:mod:`sim.flown.reconstruct`), compares it with the
reconstructed trajectory and the measured deceleration, and runs a parameter set
(:mod:`sim.flown.replay`) twice: on the measured record and on the simulated
trajectory. Every time is seconds after the entry interface.

Comparison windows: from the entry interface to the flown deploy. Altitude and
speed against the reconstruction's rows (altitudes in the flown frame); the
deceleration against every measured sample above 1 g (9.80665 m/s^2), as the
rms of simulated/measured - 1.

The record after the parachute mortar fired carries the parachute's loads, not
the entry's: a trigger that has not deployed by then would read them as a fall
below its threshold. The record is therefore used up to the mortar's recoil
signature (the first sample after the peak below 0.8 of the median of the
second before it) and continued with the simulated deceleration, scaled to the
record's mean over that last second; the results say when and by how much.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flightsw.parameters import Params
from sim.flown.data import FlownEntry
from sim.flown.reconstruct import FlownTrajectory, fly, model_atmosphere, peak
from sim.flown.replay import TriggerRun, held_record, replay
from sim.physics.frames import entry_state_record, relative_to_inertial
from sim.sensors.record import HOLD_METHOD

#: The measured deceleration is compared where it exceeds 1 g, m/s^2 (standard gravity)
COMPARE_ABOVE_MPS2 = 9.80665
#: How long past the flown deploy the trajectory is flown, s (room for a later trigger)
FLY_PAST_DEPLOY_S = 40.0
#: The mortar's recoil: a sample below this fraction of the median of the second before it
RECOIL_FRACTION = 0.8


@dataclass(frozen=True)
class FlownReport:
    """The command's result: the JSON it prints (``result``) and what the plot needs."""

    result: dict[str, Any]
    trajectory: FlownTrajectory
    record_trigger: TriggerRun
    simulated_trigger: TriggerRun


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x)))


def _one_second(time_s: np.ndarray) -> int:
    """How many samples of a record make one second."""
    return round(1.0 / float(np.median(np.diff(time_s))))


def recoil_index(entry: FlownEntry) -> int | None:
    """The record's first sample of the mortar's recoil after the peak (None: none)."""
    a = entry.record.axial_mps2
    k_peak = int(np.argmax(a))
    window = _one_second(entry.record.time_s)
    for k in range(k_peak + window, a.size):
        if a[k] < RECOIL_FRACTION * float(np.median(a[k - window:k])):
            return k
    return None


def _state_at(traj: FlownTrajectory, t: float) -> dict[str, float]:
    s = traj.state(t)
    aero = traj.aero(t)
    return {"velocity_mps": s.velocity_mps,
            "altitude_m": s.radius_m - traj.entry.planet.radius_m,
            "altitude_above_ground_m": s.radius_m - traj.entry.ground_radius_m,
            "mach": aero.mach, "dynamic_pressure_pa": aero.dynamic_pressure_pa}


def _trajectory_section(entry: FlownEntry, traj: FlownTrajectory) -> dict[str, Any]:
    rec = entry.reconstruction
    deploy = entry.mortar_fire_s
    t_rec = entry.after_entry_s(rec.time_s)
    rows = (t_rec >= 0.0) & (t_rec <= deploy)
    states = [traj.state(float(t)) for t in t_rec[rows]]
    d_alt = (np.array([s.radius_m for s in states])
             - (rec.radius_m[rows] - entry.archive_radius_offset_m))
    d_speed = np.array([s.velocity_mps for s in states]) - rec.speed_mps[rows]
    t_acc = entry.after_entry_s(entry.record.time_s)
    meas = entry.record.axial_mps2
    samples = (t_acc >= 0.0) & (t_acc <= deploy) & (meas > COMPARE_ABOVE_MPS2)
    ratio = traj.sensed_mps2(t_acc[samples]) / meas[samples]
    peak_value, peak_time = peak(traj, 0.0, deploy)
    k_peak = int(np.argmax(meas))
    archive_deploy = entry.archive_time_s(deploy)
    at_deploy = {"time_s": deploy, **_state_at(traj, deploy),
                 "reconstructed_velocity_mps": float(np.interp(archive_deploy, rec.time_s,
                                                               rec.speed_mps)),
                 "reconstructed_altitude_m": float(np.interp(archive_deploy, rec.time_s,
                                                             rec.radius_m))
                 - entry.archive_radius_offset_m - entry.planet.radius_m,
                 "reconstructed_altitude_above_ground_m": float(np.interp(
                     archive_deploy, rec.time_s, rec.radius_m)) - entry.landing_site_radius_m}
    return {
        "altitude_rms_m": _rms(d_alt), "altitude_max_abs_m": float(np.max(np.abs(d_alt))),
        "speed_rms_mps": _rms(d_speed), "speed_max_abs_mps": float(np.max(np.abs(d_speed))),
        "deceleration_rms_fraction": _rms(ratio - 1.0),
        "deceleration_mean_ratio": float(np.mean(ratio)),
        "deceleration_ratio_range": [float(ratio.min()), float(ratio.max())],
        "peak_deceleration_mps2": peak_value, "peak_time_s": peak_time,
        "measured_peak_deceleration_mps2": float(meas[k_peak]),
        "measured_peak_time_s": float(t_acc[k_peak]),
        "at_flown_deploy": at_deploy,
        "compared": {"from_s": 0.0, "to_s": deploy, "reconstruction_rows": int(rows.sum()),
                     "record_samples_above_1g": int(samples.sum())},
    }


def _record_series(entry: FlownEntry, traj: FlownTrajectory) -> tuple[Any, dict[str, Any]]:
    """The record as the trigger reads it, continued past the mortar's recoil."""
    t = entry.after_entry_s(entry.record.time_s)
    a = entry.record.axial_mps2
    hold = held_record(t, a)
    k = recoil_index(entry)
    if k is None:
        return hold, {"record_used_until_s": float(t[-1]), "mortar_recoil_s": None,
                      "continued_with_simulation": False, "continuation_scale": None}
    window = _one_second(t)
    last = slice(k - window, k)
    scale = float(np.mean(a[last]) / np.mean(traj.sensed_mps2(t[last])))
    until = float(t[k - 1])

    def reading(time_s: float) -> float:
        if time_s < t[k]:
            return hold(time_s)
        return scale * traj.aero(time_s).drag_per_mass_mps2
    return reading, {"record_used_until_s": until, "mortar_recoil_s": float(t[k]),
                     "continued_with_simulation": True, "continuation_scale": scale}


def _trigger_section(entry: FlownEntry, traj: FlownTrajectory, params: Params, fsw: str
                     ) -> tuple[dict[str, Any], TriggerRun, TriggerRun]:
    t_acc = entry.after_entry_s(entry.record.time_s)
    start = float(t_acc[0])
    end = traj.end_s
    reading, splice = _record_series(entry, traj)
    on_record = replay(params, reading, start, end)
    simulated = replay(params, lambda time_s: traj.aero(time_s).drag_per_mass_mps2, start, end)
    meas_peak = float(np.max(entry.record.axial_mps2))
    at_flown = held_record(t_acc, entry.record.axial_mps2)(entry.mortar_fire_s)

    def outcome(run: TriggerRun) -> dict[str, Any]:
        out: dict[str, Any] = {"deploy_time_s": run.deploy_time_s,
                               "deploy_reason": run.deploy_reason,
                               "entry_detected_s": run.entry_time_s,
                               "peak_passed_s": run.peak_passed_time_s,
                               "held_peak_mps2": run.held_peak_mps2,
                               "threshold_mps2": float(run.threshold_mps2[-1])}
        if run.deploy_time_s is not None:
            out["at_deploy"] = _state_at(traj, run.deploy_time_s)
        return out

    section = {"fsw": fsw, "sample_rate_hz": params.sample_rate_hz, "reading": HOLD_METHOD,
               "started_s": start, **outcome(on_record),
               "flown_deploy_time_s": entry.mortar_fire_s,
               "measured_ratio_at_flown_deploy": at_flown / meas_peak, **splice,
               "simulated": outcome(simulated)}
    if on_record.deploy_time_s is not None:
        section["deploy_minus_flown_s"] = on_record.deploy_time_s - entry.mortar_fire_s
    return section, on_record, simulated


def flown_report(entry: FlownEntry, params: Params, fsw: str,
                 atmosphere: str | None = None) -> FlownReport:
    """Fly a flown entry again and run a parameter set on its record and on the flight.

    Parameters
    ----------
    entry : FlownEntry
        The flown entry (:func:`sim.flown.data.load_flown`).
    params : Params
        The trigger's parameters.
    fsw : str
        Their name, for the results.
    atmosphere : str, optional
        A project atmosphere to fly instead of the measured one (read at the height
        above the planet's sphere).
    """
    from sim.physics.atmosphere import load_atmosphere

    end = entry.mortar_fire_s + FLY_PAST_DEPLOY_S
    if atmosphere is None:
        traj = fly(entry, end)
    else:
        model = load_atmosphere(atmosphere)
        traj = fly(entry, end, air=model_atmosphere(model, entry.planet.radius_m),
                   atmosphere=model.name)
    trigger, on_record, simulated = _trigger_section(entry, traj, params, fsw)
    rel = entry.relative_entry
    inertial = (entry.entry.speed_mps if entry.entry_frame == "inertial" else
                relative_to_inertial(rel, entry.planet.rotation_rate_rad_s).speed_mps)
    extended = next((float(t) for t in np.arange(0.0, end, 0.25)
                     if traj.air(traj.state(float(t)).radius_m).extended and t > 1.0), None)
    anchor = entry.anchor
    result = {
        "flown": entry.name, "description": entry.description,
        "entry_state": entry_state_record(entry.entry_frame, rel, inertial,
                                          entry.entry.latitude_rad, entry.entry.longitude_rad,
                                          True),
        "entry_epoch_utc": entry.entry_epoch_utc,
        "model": "rotating", "planet": entry.planet.name,
        "atmosphere": traj.atmosphere,
        "atmosphere_extended_after_s": extended,
        "datum": {"altitude_m": f"above the planet's sphere (radius {entry.planet.radius_m:.0f} "
                                "m) in the frame of the entry state",
                  "altitude_above_ground_m": "above the landing site, the archive's zero: "
                                             f"radius {entry.ground_radius_m:.0f} m in that "
                                             "frame",
                  "archive_radius_offset_m": entry.archive_radius_offset_m,
                  "entry_interface_archive_time_s": entry.entry_interface_archive_time_s},
        "trajectory": _trajectory_section(entry, traj),
        "trigger": trigger,
        "anchor": {"name": anchor.name, "altitude_rms_m": anchor.altitude_rms_m,
                   "speed_rms_mps": anchor.speed_rms_mps,
                   "deceleration_rms_fraction": anchor.deceleration_rms_fraction,
                   "peak_deceleration_mps2": anchor.peak_deceleration_mps2,
                   "peak_time_s": anchor.peak_time_s,
                   "climatology_speed_rms_mps": anchor.climatology_speed_rms_mps},
        "published": {"mortar_fire_s": entry.mortar_fire_s,
                      "measured_peak_mps2": entry.measured_peak_mps2,
                      "measured_peak_time_s": entry.measured_peak_time_s},
    }
    return FlownReport(result=result, trajectory=traj, record_trigger=on_record,
                       simulated_trigger=simulated)


def write_flown_plot(report: FlownReport, path: Path) -> None:
    """Simulated and measured deceleration with the trigger's filtered value, held peak,
    threshold and both deploys (the whole pulse, then the deploy), and speed and altitude
    against the reconstruction with their differences, against time after entry (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sim.files import save_figure_atomic

    traj = report.trajectory
    entry, res = traj.entry, report.result
    trig = res["trigger"]
    t_acc = entry.after_entry_s(entry.record.time_s)
    t = np.arange(0.0, traj.end_s, 0.1)
    states = [traj.state(float(x)) for x in t]
    rec = entry.reconstruction
    t_rec = entry.after_entry_s(rec.time_s)
    run = report.record_trigger
    deploys = [(entry.mortar_fire_s, "k", "-", f"flown deploy {entry.mortar_fire_s:.1f} s")]
    for label, d, colour in (("record", trig, "C1"), ("simulation", trig["simulated"], "C0")):
        if d["deploy_time_s"] is not None:
            deploys.append((d["deploy_time_s"], colour, "-.", f"trigger on the {label}: "
                            f"{d['deploy_reason']} {d['deploy_time_s']:.2f} s"))
    fig, axes = plt.subplots(4, 1, figsize=(10, 14))
    late = [d[0] for d in deploys]
    zoom = (min(late) - 20.0, max(late) + 5.0)
    for ax, window in ((axes[0], None), (axes[1], zoom)):
        ax.plot(t_acc, entry.record.axial_mps2, color="0.6", lw=1.5, label="measured (32 Hz)")
        ax.plot(t, traj.sensed_mps2(t), color="C0", lw=1.0,
                label=f"simulated ({traj.atmosphere} atmosphere)")
        ax.plot(run.time_s, run.filtered_mps2, color="C1", lw=0.8,
                label="trigger on the record: filtered")
        ax.plot(run.time_s, run.peak_mps2, color="C2", lw=0.8, ls="--", label="held peak")
        ax.plot(run.time_s, run.threshold_mps2, color="C3", lw=0.8, ls=":", label="threshold")
        for x, colour, style, label in deploys:
            ax.axvline(x, color=colour, lw=1.0, ls=style, label=label)
        if trig["continued_with_simulation"]:
            ax.axvline(trig["record_used_until_s"], color="0.3", lw=0.6, ls="--",
                       label=f"record used to {trig['record_used_until_s']:.2f} s (mortar "
                             "recoil), then simulated")
        ax.set_ylabel("axial deceleration, m/s$^2$")
        ax.grid(alpha=0.3)
        if window is not None:
            ax.set_xlim(*window)
            inside = (t_acc >= window[0]) & (t_acc <= window[1])
            lo = float(np.min(entry.record.axial_mps2[inside])) if inside.any() else 0.0
            hi = float(np.max(entry.record.axial_mps2[inside])) if inside.any() else 20.0
            ax.set_ylim(max(0.0, lo - 2.0), hi + 2.0)
    axes[0].set_title(f"{entry.name}: flown again over a rotating planet; fsw {trig['fsw']}",
                      fontsize=9)
    axes[0].legend(fontsize=7, loc="upper right")
    speed = np.array([s.velocity_mps for s in states])
    height = np.array([s.radius_m - entry.ground_radius_m for s in states])
    for ax, sim, recon, label, scale, unit in (
            (axes[2], speed, rec.speed_mps, "planet-relative speed", 1.0, "m/s"),
            (axes[3], height, rec.radius_m - entry.landing_site_radius_m,
             "altitude above the landing site", 1e3, "km")):
        ax.plot(t_rec, recon / scale, color="0.6", lw=1.5, label="reconstructed")
        ax.plot(t, sim / scale, color="C0", lw=1.0, label="simulated")
        ax.set_ylabel(f"{label}, {unit}")
        twin = ax.twinx()
        rows = (t_rec >= 0.0) & (t_rec <= traj.end_s)
        diff = np.interp(t_rec[rows], t, sim) - recon[rows]
        twin.plot(t_rec[rows], diff, color="C3", lw=0.8, label="simulated - reconstructed")
        twin.set_ylabel("simulated - reconstructed, " + ("m/s" if scale == 1.0 else "m"),
                        color="C3")
        ax.axvline(entry.mortar_fire_s, color="k", lw=1.0)
        ax.legend(fontsize=8, loc="upper right")
        twin.legend(fontsize=8, loc="lower left")
        ax.grid(alpha=0.3)
    axes[3].set_xlabel("time after entry interface, s")
    tr = res["trajectory"]
    fig.text(0.01, 0.005, f"altitude rms {tr['altitude_rms_m']:.1f} m, speed rms "
             f"{tr['speed_rms_mps']:.2f} m/s, deceleration rms "
             f"{100 * tr['deceleration_rms_fraction']:.2f}% (above 1 g); peak "
             f"{tr['peak_deceleration_mps2']:.2f} m/s^2 at {tr['peak_time_s']:.2f} s "
             f"(measured {tr['measured_peak_deceleration_mps2']:.2f} at "
             f"{tr['measured_peak_time_s']:.2f} s)", fontsize=8)
    fig.tight_layout(rect=(0, 0.015, 1, 1))
    save_figure_atomic(fig, path)
    plt.close(fig)

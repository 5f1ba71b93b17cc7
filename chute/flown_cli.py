"""``chute flown NAME``: a vehicle that flew, flown again, its accelerometer through the trigger.

Exit codes as in :mod:`chute.cli`: 0 the report was made, 2 bad usage or bad data
(every problem named, nothing written).
"""

from __future__ import annotations

import argparse
from typing import Any

from chute import api
from chute.contract import EXIT_OK, plot_target, print_json
from sim.config import ConfigError


def _cmd_flown(args: argparse.Namespace) -> int:
    from sim.flown.data import available_flown, load_flown
    from sim.fsw_config import check_fsw_values, load_fsw_values, resolve_fsw_path
    from sim.physics.atmosphere import available_atmospheres

    if args.name == "list":
        names = available_flown()
        if args.json:
            print_json({"flown": names})
        else:
            print("\n".join(names))
        return EXIT_OK
    problems: list[str] = []
    plot = plot_target(args.plot, problems)
    if args.atmosphere is not None and args.atmosphere not in available_atmospheres():
        problems.append(f"--atmosphere {args.atmosphere}: unknown; valid: "
                        + ", ".join(available_atmospheres()) + " (or leave it out to fly "
                        "the atmosphere measured in flight)")
    entry = None
    try:
        entry = load_flown(args.name)
    except ConfigError as exc:
        problems.extend(exc.problems)
    params = None
    fsw = args.fsw if args.fsw is not None else (entry.default_fsw if entry else None)
    if fsw is not None:
        try:
            params = check_fsw_values(load_fsw_values(fsw), f"--fsw {fsw}")
            fsw = resolve_fsw_path(fsw).stem if args.fsw is None else args.fsw
        except ConfigError as exc:
            problems.extend(exc.problems)
    if problems or entry is None or params is None:
        raise ConfigError(problems)
    result = api.flown(args.name, fsw=args.fsw, atmosphere=args.atmosphere)
    if plot is not None:
        try:
            result.plot(plot)
        except OSError as exc:
            raise ConfigError(f"--plot {plot}: cannot write: {exc.strerror or exc}") from None
    if args.json:
        print_json(result.result)
    else:
        _print_report(result.result)
    return EXIT_OK


def _print_report(r: dict[str, Any]) -> None:
    e, tr, tg, an = r["entry_state"], r["trajectory"], r["trigger"], r["anchor"]
    at = tr["at_flown_deploy"]
    print(f"{r['flown']}: {r['description']}")
    print(f"  entry state ({e['frame']}, {r['entry_epoch_utc']}): inertial "
          f"{e['inertial_velocity_mps']:.1f} m/s -> relative {e['relative_velocity_mps']:.2f} "
          f"m/s at {e['relative_flight_path_angle_deg']:.4f} deg, heading "
          f"{e['relative_heading_deg']:.4f} deg")
    print(f"  flown over a rotating {r['planet']} with J2, {r['atmosphere']} atmosphere; "
          "times after entry interface")
    print(f"  against the reconstruction, 0 to {tr['compared']['to_s']:.1f} s "
          f"(anchor: {an['name']})")
    flight = r["atmosphere"] == "flight"
    rows = (("altitude rms", f"{tr['altitude_rms_m']:.1f} m",
             f"{an['altitude_rms_m']:.1f} m" if flight else ""),
            ("speed rms", f"{tr['speed_rms_mps']:.2f} m/s", f"{an['speed_rms_mps']:.2f} m/s"
             if flight else f"{an['climatology_speed_rms_mps']:.0f} m/s with a climatology"),
            ("deceleration rms (> 1 g)", f"{100 * tr['deceleration_rms_fraction']:.2f} %",
             f"{100 * an['deceleration_rms_fraction']:.2f} %" if flight else ""),
            ("peak", f"{tr['peak_deceleration_mps2']:.2f} m/s^2 at {tr['peak_time_s']:.2f} s",
             f"{an['peak_deceleration_mps2']:.2f} m/s^2 at {an['peak_time_s']:.2f} s"
             if flight else ""),
            ("measured peak", f"{tr['measured_peak_deceleration_mps2']:.2f} m/s^2 at "
             f"{tr['measured_peak_time_s']:.2f} s", ""))
    for name, ours, theirs in rows:
        print(f"    {name:>26}: {ours:<32} {'anchor ' + theirs if theirs else ''}".rstrip())
    print(f"  at the flown deploy {at['time_s']:.1f} s: {at['velocity_mps']:.1f} m/s "
          f"(reconstructed {at['reconstructed_velocity_mps']:.1f}), "
          f"{at['altitude_above_ground_m'] / 1e3:.3f} km above ground (reconstructed "
          f"{at['reconstructed_altitude_above_ground_m'] / 1e3:.3f}), Mach {at['mach']:.3f}, "
          f"q {at['dynamic_pressure_pa']:.0f} Pa")
    print(f"  trigger {tg['fsw']} at {tg['sample_rate_hz']:g} Hz on the measured record "
          f"({tg['reading']})")
    if tg["continued_with_simulation"]:
        print(f"    record used to {tg['record_used_until_s']:.2f} s (the mortar's recoil at "
              f"{tg['mortar_recoil_s']:.2f} s), then the simulated deceleration x "
              f"{tg['continuation_scale']:.4f}")
    for label, d in (("on the record", tg), ("on the simulation", tg["simulated"])):
        if d["deploy_time_s"] is None:
            print(f"    {label:>18}: no deploy by {r['trajectory']['compared']['to_s']:.1f} s")
            continue
        a = d["at_deploy"]
        print(f"    {label:>18}: {d['deploy_reason']} deploy at {d['deploy_time_s']:.2f} s, "
              f"{a['velocity_mps']:.1f} m/s, Mach {a['mach']:.3f}, q "
              f"{a['dynamic_pressure_pa']:.0f} Pa, {a['altitude_above_ground_m'] / 1e3:.3f} km "
              "above ground")
    print(f"    flown deploy {tg['flown_deploy_time_s']:.1f} s, where the measured deceleration "
          f"was {tg['measured_ratio_at_flown_deploy']:.4f} of its peak")


def add_parsers(sub: Any) -> None:
    """``chute flown``."""
    fl = sub.add_parser("flown", help="fly a vehicle that flew (list: the known ones) and feed "
                        "its measured accelerometer through a parameter set")
    fl.add_argument("name", help="a flown entry in configs/flown (pathfinder), its folder, or "
                    "`list`")
    fl.add_argument("--fsw", metavar="PARAMS", help="the parameter set (configs/fsw name or "
                    "TOML path); default the entry's own (pathfinder: the Pathfinder-class "
                    "designed set)")
    fl.add_argument("--atmosphere", metavar="NAME", help="fly this atmosphere model (read at "
                    "the height above the planet's sphere) instead of the one measured in "
                    "flight")
    fl.add_argument("--json", action="store_true")
    fl.add_argument("--plot", metavar="FILE.png", help="deceleration (simulated, measured, the "
                    "trigger's filtered value, held peak, threshold and both deploys), speed "
                    "and altitude against the reconstruction")
    fl.set_defaults(func=_cmd_flown)

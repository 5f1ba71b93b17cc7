"""``chute``: command-line interface.

Exit codes: 0 ok, 1 a check or run failed, 2 bad usage or bad config (every
problem named, nothing written).
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from chute import api
from chute.contract import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_USAGE,
    INTERRUPT,
    Parser,
    add_override_args,
    add_scenario_args,
    check_out_dir,
    error,
    finite,
    float_list,
    history_target,
    output_file,
    overrides_from_args,
    plot_target,
    preflight_warnings,
    print_json,
    print_run,
    scenario_from_args,
    writable_dir_problem,
    write_outputs,
)
from chute.hil_cli import add_fsw_process_args
from chute.review import write_campaign_report, write_design_report
from sim.ccore import BuildError
from sim.config import ConfigError

if TYPE_CHECKING:
    from sim.closedloop.fault_scenarios import Check
    from sim.physics.entry import EntryCase

# ------------------------------------------------------------------ paper


def _cmd_paper_table2(args: argparse.Namespace) -> int:
    from sim.studies.paper import table2

    rows = table2()
    if args.json:
        print_json(rows)
        return EXIT_OK
    print("Table 2, Kaplan atmospheres: two-layer model (docs/reference.md section 2) vs printed")
    print(f"{'atm':>3} | {'beta 1e-5/ft':>26} | {'surface rho 1e-5 slug/ft3':>26} | "
          f"{'artificial rho 1e-5 slug/ft3':>28}")
    print(f"{'':>3} | {'model  printed  err':>26} | {'model  printed  err':>26} | "
          f"{'model  printed  err':>28}")
    for r in rows:
        cells = []
        for key, width in (("beta_per_ft", 26), ("surface_density_slug_ft3", 26),
                           ("artificial_surface_density_slug_ft3", 28)):
            cells.append(f"{r[key] * 1e5:7.4f} {r[key + '_printed'] * 1e5:7.3f} "
                         f"{r[key + '_rel_error'] * 100:+6.2f}%".rjust(width))
        print(f"{r['atmosphere']:>3} | " + " | ".join(cells))
    print("J's printed artificial surface density (27.55) is a misprint: see docs/validation.md")
    return EXIT_OK


def _cmd_paper_table1(args: argparse.Namespace) -> int:
    from sim.studies.paper import table1

    rows = [r.as_dict() for r in table1()]
    if args.json:
        print_json(rows)
        return EXIT_OK
    print("Table 1: velocity and altitude at 12% of peak D/m, after the peak (the note's "
          "conditions: 25,000 ft/s from 1,089,000 ft, m/(C_D A) = 0.2 slug/ft^2; "
          "docs/validation.md)")
    print(f"{'atm':>3} {'angle':>6} | {'V fps':>7} {'h ft':>7} | {'V fps':>8} {'h ft':>8} "
          f"{'dV':>6} {'dh':>6} | {'V fps':>8} {'h ft':>8} "
          f"| {'peak g':>7} {'Mach':>6} {'q psf':>6} {'heat n3':>7} | {'trop ft':>7} where")
    print(f"{'':>3} {'deg':>6} | {'printed':>15} | {'computed, continuous; % off printed':>31} | "
          f"{'100 Hz sample':>17} |")
    for r in rows:
        where = "troposphere" if r["deploy_in_troposphere"] else "stratosphere"
        pv, ph = r["velocity_fps_printed"], r["altitude_ft_printed"]
        dv = f"{100 * (r['velocity_fps'] / pv - 1):+5.1f}%" if pv else f"{'-':>6}"
        dh = f"{100 * (r['altitude_ft'] / ph - 1):+5.1f}%" if ph else f"{'-':>6}"
        print(f"{r['atmosphere']:>3} {r['entry_angle_deg']:6.0f} | "
              f"{pv or 0:7.0f} {ph or 0:7.0f} | "
              f"{r['velocity_fps']:8.1f} {r['altitude_ft']:8.0f} {dv} {dh} | "
              f"{r['velocity_fps_sampled']:8.1f} "
              f"{r['altitude_ft_sampled']:8.0f} | {r['peak_decel_g']:7.2f} {r['mach']:6.3f} "
              f"{r['dynamic_pressure_psf']:6.2f} {r['heating_ratio_n3']:7.3f} | "
              f"{r['tropopause_altitude_ft']:7.0f} {where}")
    return EXIT_OK


def _cmd_paper_eq7(args: argparse.Namespace) -> int:
    from sim.studies.paper import eq7

    r = args.ratio
    if not (0.0 < r <= 1.0):
        hint = " (a percentage? give 0.12 for 12%)" if 1.0 < r <= 100.0 else ""
        raise ConfigError(f"--ratio = {r:g} (dimensionless) is out of range; allowed (0, 1]{hint}")
    v = args.entry_velocity_fps
    if v is not None and not (v > 0.0):
        raise ConfigError(f"--entry-velocity-fps = {v:g} fps is out of range; allowed (0, inf)")
    out = eq7(r, v)
    if args.json:
        print_json(out)
        return EXIT_OK
    print(f"Eq 7 roots for a/a_max = {r:g}:")
    print(f"  post_peak V/V_E = {out['post_peak']:.6f}   (after the peak: the trigger's root)")
    print(f"  pre_peak  V/V_E = {out['pre_peak']:.6f}   (before the peak)")
    if v is not None:
        print(f"  with V_E = {v:g} ft/s: {out['post_peak_velocity_fps']:.1f} ft/s after, "
              f"{out['pre_peak_velocity_fps']:.1f} ft/s before the peak")
    return EXIT_OK


def _cmd_paper_fig(args: argparse.Namespace) -> int:
    from sim.studies.paper import write_fig1, write_fig2

    out = Path(args.out)
    check_out_dir(out)
    try:
        path = (write_fig1 if args.paper_cmd == "fig1" else write_fig2)(out)
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot write the figure: {exc.strerror or exc}") from None
    if args.paper_cmd == "fig2" and args.json:
        print_json({"figure": str(path), "max_deployment_velocity": _fig2_rows()})
        return EXIT_OK
    print(str(path))
    if args.paper_cmd == "fig2":
        for row in _fig2_rows():
            print(f"  {row['atmosphere']}: beta = {row['beta_per_ft'] * 1e5:.4f}e-5 /ft, "
                  f"max deployment velocity {row['max_deployment_velocity_fps_n3']:.1f} ft/s "
                  f"(n = 3.0), {row['max_deployment_velocity_fps_n3_5']:.1f} ft/s (n = 3.5)")
    return EXIT_OK


def _fig2_rows() -> list[dict[str, object]]:
    import numpy as np

    from sim.physics.atmosphere import load_atmosphere
    from sim.studies.paper import KAPLAN_ATMOSPHERES, fig2_data
    from sim.units import FT_M

    betas = np.array([load_atmosphere(a).model.beta_per_m * FT_M for a in KAPLAN_ATMOSPHERES])
    d = fig2_data(betas)
    return [{"atmosphere": a, "beta_per_ft": float(betas[i]),
             "max_deployment_velocity_fps_n3": float(d["n3"][i]),
             "max_deployment_velocity_fps_n3_5": float(d["n3.5"][i])}
            for i, a in enumerate(KAPLAN_ATMOSPHERES)]


# ------------------------------------------------------------- atmosphere


def _cmd_atmosphere(args: argparse.Namespace) -> int:
    from sim.physics.atmosphere import available_atmospheres, load_atmosphere
    from sim.units import FT_M

    if args.list:
        for name in available_atmospheres():
            print(name)
        return EXIT_OK
    if args.name is None:
        raise ConfigError("give an atmosphere name (or --list); valid: "
                          + ", ".join(available_atmospheres()))
    atm = load_atmosphere(args.name)
    if args.altitude_m is None and args.altitude_ft is None:
        raise ConfigError("give --altitude-m or --altitude-ft")
    if args.altitude_m is not None and args.altitude_ft is not None:
        raise ConfigError("give --altitude-m or --altitude-ft, not both")
    alts = args.altitude_m if args.altitude_m is not None else [h * FT_M for h in args.altitude_ft]
    problems = []
    for h in alts:
        try:
            atm.check_altitude(h)
        except ConfigError as exc:
            problems.extend(exc.problems)
    if problems:
        raise ConfigError(problems)
    rows = []
    for h in alts:
        rho, p, t, a = atm.state(h)
        rows.append({"altitude_m": h, "density_kg_m3": rho, "pressure_pa": p,
                     "temperature_k": t, "speed_of_sound_mps": a})
    if args.json:
        print_json({"atmosphere": atm.name, "levels": rows})
        return EXIT_OK
    print(f"atmosphere {atm.name}: {atm.description}")
    print(f"{'h m':>10} {'rho kg/m3':>12} {'p Pa':>12} {'T K':>9} {'a m/s':>9}")
    for r in rows:
        print(f"{r['altitude_m']:10.1f} {r['density_kg_m3']:12.5e} {r['pressure_pa']:12.5e} "
              f"{r['temperature_k']:9.3f} {r['speed_of_sound_mps']:9.3f}")
    return EXIT_OK


# ------------------------------------------------------------- trajectory


#: The most RK4 steps ``chute trajectory`` may be asked for (--max-time-s / --dt-s): at
#: about 20 us and 130 bytes a step, interpreted, the bound keeps one command under a
#: minute and a third of a gigabyte.
TRAJECTORY_MAX_STEPS = 2_000_000


def _trajectory_case(args: argparse.Namespace) -> EntryCase:
    """The entry ``chute trajectory``'s options describe; every problem named at once."""
    from sim.physics.atmosphere import load_atmosphere
    from sim.physics.entry import EntryCase, entry_state_problems
    from sim.physics.vehicle import constant_cd_vehicle, load_vehicle
    from sim.units import FT_M, SLUG_FT2_KG_M2

    problems: list[str] = []

    def get(name: str, m_value, ft_value, unit_pair=("m", "ft"), factor=FT_M):
        if m_value is not None and ft_value is not None:
            problems.append(f"give --{name}-{unit_pair[0]} or --{name}-{unit_pair[1]}, not both")
            return None
        if m_value is not None:
            return m_value
        if ft_value is not None:
            return ft_value * factor
        return None

    v = get("entry-velocity", args.entry_velocity_mps, args.entry_velocity_fps, ("mps", "fps"))
    h = get("entry-altitude", args.entry_altitude_m, args.entry_altitude_ft)
    if args.m_over_cda_slug_ft2 is not None and args.vehicle is not None:
        problems.append("give --vehicle or --m-over-cda-slug-ft2, not both")
    if not (0.0 < args.ratio < 1.0):
        problems.append(f"--ratio = {args.ratio:g} (dimensionless) is out of range; allowed (0, 1)"
                        + (" (a percentage? give 0.12 for 12%)" if args.ratio > 1 else ""))
    if not (0.0 < args.max_time_s <= 1e5):
        problems.append(f"--max-time-s = {args.max_time_s:g} s is out of range; "
                        "allowed (0, 100000] s")
    if not (0.0 < args.dt_s <= 1.0):
        problems.append(f"--dt-s = {args.dt_s:g} s is out of range; allowed (0, 1] s")
    elif 0.0 < args.max_time_s and args.max_time_s / args.dt_s > TRAJECTORY_MAX_STEPS:
        problems.append(
            f"--max-time-s {args.max_time_s:g} / --dt-s {args.dt_s:g} = "
            f"{args.max_time_s / args.dt_s:.3g} steps; at most {TRAJECTORY_MAX_STEPS:,} "
            "(about 40 s and 0.3 GB); raise --dt-s or lower --max-time-s")
    if not (0.0 < args.sample_rate_hz <= 1e5):
        problems.append(f"--sample-rate-hz = {args.sample_rate_hz:g} Hz is out of range; "
                        "allowed (0, 100000] Hz")
    elif args.dt_s > 0 and abs(round(1 / (args.sample_rate_hz * args.dt_s))
                               - 1 / (args.sample_rate_hz * args.dt_s)) > 1e-9:
        problems.append(f"--sample-rate-hz {args.sample_rate_hz:g} is not a whole number of "
                        f"--dt-s {args.dt_s:g} steps")
    # option errors and config/case errors are reported together, in one pass
    atm = vehicle = None
    try:
        atm = load_atmosphere(args.atmosphere)
    except ConfigError as exc:
        problems.extend(exc.problems)
    try:
        if args.m_over_cda_slug_ft2 is not None:
            vehicle = constant_cd_vehicle(args.m_over_cda_slug_ft2 * SLUG_FT2_KG_M2)
        else:
            vehicle = load_vehicle(args.vehicle or "paper_capsule")
    except ConfigError as exc:
        problems.extend(exc.problems)
    case = None
    if atm is not None and vehicle is not None:
        try:
            case = EntryCase(
                atmosphere=atm,
                vehicle=vehicle,
                entry_velocity_mps=v if v is not None else 25_000.0 * FT_M,
                entry_flight_path_angle_rad=math.radians(args.entry_angle_deg),
                entry_altitude_m=h if h is not None else 1.089e6 * FT_M,
                gravity_model=args.gravity,
                flat_planet=args.flat_planet,
            )
        except ConfigError as exc:
            problems.extend(exc.problems)
    if case is None:
        # the entry state's own problems, named beside a bad atmosphere or vehicle
        for p in entry_state_problems(v if v is not None else 25_000.0 * FT_M,
                                      math.radians(args.entry_angle_deg)):
            if p not in problems:
                problems.append(p)
    if problems or case is None:
        raise ConfigError(problems)
    return case


def _print_trajectory(out: dict[str, Any]) -> None:
    print(f"entry into {out['atmosphere']} at {out['entry_angle_deg']:g} deg, "
          f"V_E = {out['entry_velocity_mps']:.1f} m/s, h_E = {out['entry_altitude_m']:.0f} m; "
          f"ended: {out['end_reason']} at {out['end_time_s']:.2f} s")
    ratio = out["ratio"]
    for label, key in (("peak", "peak"), ("peak (sampled)", "peak_sampled"),
                       (f"{ratio:g} x peak", "crossing"),
                       (f"{ratio:g} x peak (sampled)", "crossing_sampled")):
        p = out[key]
        if p is None:
            print(f"  {label:>22}: " + ("none: the capsule skipped out of the atmosphere"
                                        if out["skipped_out"] and "x peak" in label
                                        else "not reached"))
            continue
        print(f"  {label:>22}: t = {p['time_s']:9.3f} s  V = {p['velocity_mps']:9.2f} m/s  "
              f"h = {p['altitude_m']:9.1f} m  D/m = {p['sensed_decel_g']:7.3f} g  "
              f"M = {p['mach']:6.3f}  q = {p['dynamic_pressure_pa']:8.1f} Pa  "
              f"heat(n=3) = {p['heating_ratio_n3']:.3f}")


def _cmd_trajectory(args: argparse.Namespace) -> int:
    from sim.studies.entry_report import entry_report

    case = _trajectory_case(args)
    flown = entry_report(case, ratio=args.ratio, dt_s=args.dt_s, max_time_s=args.max_time_s,
                         sample_rate_hz=args.sample_rate_hz)
    out = {
        "atmosphere": case.atmosphere.name, "entry_angle_deg": args.entry_angle_deg,
        "entry_velocity_mps": case.entry_velocity_mps, "entry_altitude_m": case.entry_altitude_m,
        "mass_over_area_kg_m2": case.vehicle.mass_over_area_kg_m2, "gravity": args.gravity,
        "flat_planet": args.flat_planet, "ratio": args.ratio, "dt_s": args.dt_s,
        "sample_rate_hz": args.sample_rate_hz, "end_reason": flown["end_reason"],
        "end_time_s": flown["end_time_s"],
        "peak": flown["peak"], "peak_sampled": flown["peak_sampled"],
        "crossing": flown["crossing"], "crossing_sampled": flown["crossing_sampled"],
        "skipped_out": flown["skipped_out"],
    }
    if args.json:
        print_json(out)
    else:
        _print_trajectory(out)
    return EXIT_OK if out["crossing"] is not None else EXIT_FAILED


# -------------------------------------------------------------------- run


def _cmd_run(args: argparse.Namespace) -> int:
    problems: list[str] = []
    plot = plot_target(args.plot, problems)
    history = history_target(args.history, problems)
    if args.plant == "jsbsim" and (plot is not None or history is not None):
        problems.append("--plot and --history need the 3-DOF plant's history; it is not "
                        "kept with --plant jsbsim")
    record = None
    if args.accel_record is not None:
        from sim.sensors.record import read_accel_record

        if args.plant == "jsbsim":
            problems.append("--accel-record drives the 3-DOF run's trigger; give it without "
                            "--plant jsbsim")
        try:
            record = read_accel_record(args.accel_record)
            if args.accel_record_shift_s:
                record = record._replace(time_s=record.time_s + args.accel_record_shift_s)
        except ConfigError as exc:
            problems.extend(f"--accel-record: {p}" for p in exc.problems)
    elif args.accel_record_shift_s:
        problems.append("--accel-record-shift-s shifts an --accel-record; give one")
    if args.fsw_core == "c" and (args.plant == "jsbsim" or args.accel_record is not None):
        problems.append("--fsw-core c flies the 3-DOF plant's compiled loop; give it without "
                        "--plant jsbsim and --accel-record")
    scenario = scenario_from_args(args, problems)
    if scenario is not None and scenario.entry.model == "rotating" and (
            args.plant == "jsbsim" or record is not None):
        from sim.closedloop.scenario import planar_only_problem

        problems.append(planar_only_problem(scenario, "--plant jsbsim" if args.plant == "jsbsim"
                                            else "--accel-record"))
    if problems or scenario is None:
        raise ConfigError(problems)
    warnings = preflight_warnings(scenario, args.strict)
    flight = api.fly(scenario, history=plot is not None or history is not None,
                     plant=args.plant, accel_record=record, warnings=warnings,
                     fsw_core=args.fsw_core)
    result = flight.run
    write_outputs(result, plot, history)
    if args.json:
        print_json(flight.result)
    else:
        print_run(result)
    return EXIT_OK if result.deployed and result.passed else EXIT_FAILED


def _cmd_aoa_study(args: argparse.Namespace) -> int:
    from sim.studies.aoa_study import study, write_plot

    problems: list[str] = []
    plot = plot_target(args.plot, problems)
    for a in args.amplitudes_deg:
        if not 0.0 <= a <= 45.0:
            problems.append(f"--amplitudes-deg {a:g} is out of range; allowed [0, 45] deg")
    if not args.amplitudes_deg:
        problems.append("--amplitudes-deg: give at least one amplitude")
    if problems:
        raise ConfigError(problems)
    rows, runs = study(args.amplitudes_deg)
    if plot is not None:
        write_plot(runs, plot)
    if args.json:
        print_json(rows)
        return EXIT_OK
    print("6-DOF (JSBSim) nominal entry, Apollo-like spherical cap (modified Newtonian), "
          "reading = body-axis aerodynamic force / m")
    print(f"  {'alpha0':>6} {'amp@pk':>7} {'amp@12%':>7} {'err@pk':>8} {'err@12%':>8} "
          f"{'steady':>7} {'V_true':>8} {'V_bias':>8} {'V_nobias':>8} {'dV bias':>8} "
          f"{'dV none':>8}")
    for r in rows:
        print(f"  {r['amplitude_deg']:>6g} {r['alpha_amplitude_at_peak_deg']:>7.2f} "
              f"{r['alpha_amplitude_at_12pct_deg']:>7.2f} {r['reading_error_at_peak']:>+8.4%} "
              f"{r['reading_error_at_12pct']:>+8.4%} {r['steady_reading_ratio'] - 1:>+7.2%} "
              f"{r['deploy_velocity_true_drag_mps']:>8.2f} "
              f"{r['deploy_velocity_reading_bias_mps']:>8.2f} "
              f"{r['deploy_velocity_reading_no_bias_mps']:>8.2f} "
              f"{r['deploy_velocity_error_bias']:>+8.3%} "
              f"{r['deploy_velocity_error_no_bias']:>+8.3%}")
    return EXIT_OK


def _cmd_crosscheck(args: argparse.Namespace) -> int:
    from sim.jsbsim import crosscheck as xc

    if args.rotating:
        return _crosscheck_report(
            args, "rotating 3-DOF RK4 vs JSBSim 1.3.3 (AB4, its inertial frame) over the same "
            "rotating sphere, with and without J2", xc.ROTATING_LIMITS,
            [xc.compare_rotating(c) for c in xc.rotating_cases()],
            (("peak rel", "peak_rel"), ("V rel", "velocity_rel"), ("r m", "radius_m"),
             ("ground m", "ground_m"), ("gamma deg", "flight_path_angle_deg"),
             ("psi deg", "heading_deg")))
    return _crosscheck_report(
        args, "3-DOF RK4 vs JSBSim 1.3.3 (AB4), same planet, atmosphere, vehicle and step",
        xc.LIMITS, [xc.compare(c) for c in xc.default_cases()],
        (("peak rel", "peak_rel"), ("t_peak s", "peak_time_s"),
         ("V12 m/s", "velocity_at_12pct_mps"), ("t_M2 s", "mach2_time_s"),
         ("V rel", "velocity_rel"), ("h m", "altitude_m")))


def _crosscheck_report(args: argparse.Namespace, title: str, limits: dict[str, float],
                       results: list[dict[str, Any]], columns: tuple[tuple[str, str], ...]
                       ) -> int:
    """The cross-check's results as JSON or a table (one row per case, a column per
    compared quantity); exit 1 if any case misses a limit."""
    if args.json:
        print_json(results)
    else:
        print(f"{title}; limits: " + ", ".join(f"{k} {v:g}" for k, v in limits.items()))
        width = max(len(r["name"]) for r in results)
        print(f"  {'case':<{width}} " + " ".join(f"{h:>10}" for h, _ in columns))
        for r in results:
            print(f"  {r['name']:<{width}} " + " ".join(f"{r[k]:>10.2e}" for _, k in columns)
                  + f"  {'pass' if r['passed'] else 'FAIL'}")
    return EXIT_OK if all(r["passed"] for r in results) else EXIT_FAILED


# --------------------------------------------------------------- scenario


def f13_command_line_checks() -> list[Check]:
    """F13's command-line half: ``chute run`` of the wrong-unit scenario exits 2 naming
    each problem, and writes nothing (no plot, nothing on stdout)."""
    import contextlib
    import io
    import tempfile

    from sim.closedloop.fault_scenarios import Check, f13_message_checks, write_f13_configs

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        scn = write_f13_configs(d)
        plot = d / "plot.png"
        err, so = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(so):
            code = main(["run", "--scenario", str(scn), "--json", "--plot", str(plot)])
        written = plot.exists()
    return [
        Check("F13 (chute run): rejected before anything runs", "exit code 2", str(code),
              code == 2),
        *f13_message_checks("chute run", err.getvalue()),
        Check("F13 (chute run): nothing written", "no plot, nothing on stdout",
              f"plot exists: {written}, stdout {len(so.getvalue())} chars",
              not written and so.getvalue() == ""),
    ]


def _cmd_scenario(args: argparse.Namespace) -> int:
    from hil.link_faults import LINK_CASES, run_link_case
    from sim.closedloop.fault_scenarios import FAULT_CASES, run_fault_case

    titles = {c.id: c.title for c in FAULT_CASES.values()}
    titles.update({k: t for k, (t, _) in LINK_CASES.items()})
    target = args.id
    if target == "list":
        if args.json:
            print_json([{"id": k, "title": t} for k, t in titles.items()])
        else:
            for k, t in titles.items():
                print(f"{k:>8}  {t}")
        return EXIT_OK
    by_upper = {k.upper(): k for k in titles}
    if target == "all":
        ids = list(titles)
    elif target.upper() in by_upper:
        ids = [by_upper[target.upper()]]
    else:
        raise ConfigError(f"unknown fault scenario '{target}'; valid: list, all, "
                          + ", ".join(titles))
    results = [run_link_case(i) if i in LINK_CASES
               else run_fault_case(i, f13_command_line_checks() if i == "F13" else ())
               for i in ids]
    if args.json:
        print_json(results)
    else:
        for r in results:
            print(f"{r['id']}: {'PASS' if r['passed'] else 'FAIL'}  {r['title']}")
            for c in r["checks"]:
                print(f"   [{'pass' if c['passed'] else 'FAIL'}] {c['name']}\n"
                      f"          expected {c['expected']}; got {c['got']}")
    return EXIT_OK if all(r["passed"] for r in results) else EXIT_FAILED


# -------------------------------------------------------------------- fsw


def _cmd_fsw_params(args: argparse.Namespace) -> int:
    from flightsw.parameters import PARAMETERS
    from sim.fsw_config import parameters_markdown

    if args.markdown:
        print(parameters_markdown(), end="")
    elif args.json:
        print_json([p._asdict() for p in PARAMETERS])
    else:
        for p in PARAMETERS:
            print(f"{p.number:>3} {p.param_id:<16} {p.name:<34} {p.range_text():<28} "
                  f"default {p.default}")
    return EXIT_OK


def _cmd_fsw_design(args: argparse.Namespace) -> int:
    from flightsw.design import design_deploy_ratio

    if args.mission is not None:
        return _fsw_design_mission(args)
    # the corridor design's options mean nothing to Eq 7's: refused, never ignored
    given = [flag for flag, value in (
        ("--runs", args.runs), ("--seed", args.seed), ("--out", args.out),
        ("--plot", args.plot), ("--set", args.settings or None),
        ("--preliminary", args.preliminary or None), ("--compare", args.compare or None),
        ("--no-alternatives", args.no_alternatives or None), ("--report", args.report))
        if value is not None]
    if given:
        raise ConfigError(f"{', '.join(given)}: only with --mission CAMPAIGN (the design from "
                          "a corridor); --max-deploy-velocity-mps designs the ratio alone")
    if args.max_deploy_velocity_mps is None:
        raise ConfigError("fsw design needs --max-deploy-velocity-mps V (Eq 7) or --mission "
                          "CAMPAIGN --out PARAMS.toml (a design from the corridor)")
    try:
        d = design_deploy_ratio(args.max_deploy_velocity_mps, args.entry_velocity_mps,
                                args.entry_velocity_uncertainty, args.aoa_bias)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if args.json:
        print_json(d._asdict())
        return EXIT_OK
    print(f"deploy_ratio = {d.deploy_ratio:.6f}   aoa_bias = {d.aoa_bias:g}   "
          f"threshold = {d.threshold_factor:.6f} x peak")
    print(f"  design V/V_E = {d.velocity_ratio_design:.6f} (Eq 7 post-peak root)")
    print(f"  deploy velocity: <= {d.deploy_velocity_max_mps:.1f} m/s (highest V_E, reading "
          f"{d.aoa_bias:.0%} low at deploy), {d.deploy_velocity_nominal_mps:.1f} m/s nominal, "
          f">= {d.deploy_velocity_min_mps:.1f} m/s (lowest V_E)")
    return EXIT_OK


def _fsw_design_mission(args: argparse.Namespace) -> int:
    """``fsw design --mission``: derive the set from the corridor, qualify it, write it
    (:func:`chute.api.design`; the options are checked here, by their flags, first)."""
    from sim.campaign.design import runs_problem
    from sim.campaign.spec import load_campaign
    from sim.closedloop.scenario import planar_only_problem

    problems = []
    out = Path(args.out) if args.out else None
    if out is None:
        problems.append("--mission needs --out PARAMS.toml")
    elif out.suffix != ".toml":
        problems.append(f"--out {out}: the file name must end in .toml")
    else:
        output_file(out, "--out", problems)  # before the design runs, not after
    if args.max_deploy_velocity_mps is not None:
        problems.append("--max-deploy-velocity-mps and --mission are two designs; give one")
    if args.runs is not None and args.runs < 1:
        problems.append(f"--runs {args.runs}: must be >= 1")
    plot = plot_target(args.plot, problems)
    report_dir = _report_dir(args, problems)
    n_before = len(problems)
    overrides = overrides_from_args(args, problems)
    spec = None
    if len(problems) == n_before:
        try:
            spec = load_campaign(args.mission, runs=args.runs, seed=args.seed,
                                 overrides=overrides)
        except ConfigError as exc:
            problems.extend(exc.problems)
    if spec is not None and (rotating := planar_only_problem(spec.baseline, "fsw design "
                                                              "(its truth corridor)")):
        problems.append(rotating)
    if spec is not None and (few := runs_problem(spec.runs, args.preliminary)):
        problems.append(few)
    if problems or spec is None:
        raise ConfigError(problems)
    assert out is not None
    try:
        d = api.design(spec, preliminary=args.preliminary, compare=args.compare,
                       alternatives=not args.no_alternatives, progress=not args.json)
        INTERRUPT.check()  # the commit point: an interrupt a finalizer swallowed stops here
        if not d.refused:
            _write_design(d, out, plot)
        if report_dir is not None:  # a refused design's review too: why, and what would do
            _write_report(report_dir, lambda: write_design_report(d.report, report_dir))
        if d.refused:
            return _design_refused(args, d.report)
    except KeyboardInterrupt:  # the output is written last, atomically: nothing yet
        print("chute: interrupted; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    return _print_design(args, d.report, out)


def _report_dir(args: argparse.Namespace, problems: list[str]) -> Path | None:
    """``--report DIR``: a directory that can be written (problems appended)."""
    if getattr(args, "report", None) is None:
        return None
    where = Path(args.report)
    if problem := writable_dir_problem(where):
        problems.append(f"--report {where}: {problem}")
    return where


def _write_report(where: Path, write: Any) -> None:
    """Write the review report (:mod:`chute.review`); a failure is exit 2 naming it."""
    try:
        write()
    except OSError as exc:
        raise ConfigError(f"--report {where}: cannot write: {exc.strerror or exc}") from None


def _write_design(d: Any, out: Path, plot: Path | None) -> None:
    """The designed set's file (and its sensitivity chart), a failure exit 2 naming it."""
    try:
        if plot is not None:
            d.plot_sensitivity(plot)
        d.write(out)
    except (OSError, api.InputError) as exc:
        text = "; ".join(exc.problems) if isinstance(exc, api.InputError) else (
            exc.strerror or str(exc))
        raise ConfigError(f"cannot write the design's outputs: {text}; the parameter file "
                          "was not written") from None


def _print_design(args: argparse.Namespace, report: dict[str, Any], out: Path) -> int:
    from sim.campaign.design import DESIGNED, MIN_QUALIFYING_RUNS

    if args.json:
        print_json(report)
        return EXIT_OK
    check, base = report["verification"], report["starting"]
    if report["preliminary"]:
        print(f"chute: warning: {out} is a preliminary draft from {report['runs']} runs, not "
              f"qualified (the 3-sigma tails need {MIN_QUALIFYING_RUNS})", file=sys.stderr)
    print(f"designed {out} for mission {report['mission']} ({report['runs']} runs, seed "
          f"{report['seed']})" + (" [preliminary, not qualified]" if report["preliminary"]
                                  else ""))
    _print_invalid_draws(report["invalid_draws"])
    for k in DESIGNED:
        if k in report["parameters"]:
            print(f"  {k:<34} {report['parameters'][k]!s:>12}   "
                  f"(was {report['starting_parameters'].get(k)!s})")
    for label, v in (("designed", check), ("starting", base)):
        lo, hi = v["success_interval_95"]
        print(f"  {label}: success {v['success_probability']:.4f} [{lo:.4f}, {hi:.4f}]  "
              f"deploys {v['deploy_reasons']}")
        for name, m in v["margins"].items():
            print(f"      {name:<24} 3-sigma tail {m['tail']:>10.4g}  limit {m['limit']:>9.4g}"
                  f"  margin {m['margin']:+.1%}")
    print(f"  backup: {report['parameters'].get('backup_kind')} "
          f"({report['rationale']['backup_kind']['rule']})")
    if "comparison" in report:
        _print_comparison(report["comparison"])
    for p in report.get("report_files", []):
        print(f"  report: {p}")
    return EXIT_OK


def _design_refused(args: argparse.Namespace, report: dict[str, Any]) -> int:
    """No qualifying set: name the binding limit and what would qualify (the nominal's
    window in the box and, unless ``--no-alternatives``, each knob's nearest verified
    value: :mod:`sim.campaign.feasibility`), write nothing but the report, exit 1."""
    if args.json:
        print_json(report)
    for p in report["problems"]:
        error(p)
    if n_bad := report.get("invalid_draws", {}).get("count", 0):
        error(f"{n_bad} of the corridor's runs are invalid draws (inputs a model refuses), "
              "not counted; --json lists them")
    if "nominal_window" in report:
        error(report["nominal_window"]["text"])
    found = [a for a in report.get("alternatives", []) if a["qualified"]]
    if found:
        error("feasible, each alone with the rest of the mission as it is, with "
              + ", or ".join(f"{a['shown']} (--set {a['set']}={a['value']:g})" for a in found))
    for a in report.get("alternatives", []):
        if not a["qualified"]:
            error(f"{a['set']}: {a['why']}")
    if "comparison" in report and not args.json:
        _print_comparison(report["comparison"])
    error(f"nothing written; the binding limit is {report['binding_limit']}")
    return EXIT_FAILED


def _print_comparison(rows: list[dict[str, Any]]) -> None:
    """The backup comparison, a line per choice."""
    print("  backup comparison (each alone, same runs):")
    for r in rows:
        wide = r["widest_flight_path_angle_3sigma_deg"]
        worst = (min(r["margins"].values(), key=lambda m: m["margin"])["margin"]
                 if r.get("margins") else None)
        print(f"    {r['backup']:<16} {'qualified' if r['qualified'] else 'not qualified':<14}"
              + (f" smallest margin {worst:+.1%}" if worst is not None else "")
              + (f"; widest FPA 3-sigma {wide:.3g} deg" if wide is not None
                 else f"; no FPA 3-sigma qualifies ({r['widest'].get('why', '')})"))


# ------------------------------------------------------------------ main


# --------------------------------------------------------------- campaign


def _cmd_campaign(args: argparse.Namespace) -> int:
    if args.target == "summary":
        return _campaign_summary(args)
    if args.dir is not None:
        raise ConfigError(f"unexpected argument {args.dir!r} (only `chute campaign summary DIR` "
                          "takes a directory)")
    from sim.campaign.runner import run_only
    from sim.campaign.spec import load_campaign

    problems: list[str] = []
    _gate_flag_problems(args, problems)
    if args.workers is not None and args.workers < 1:
        problems.append(f"--workers = {args.workers} must be >= 1")
    if args.keep_history < 0:
        problems.append(f"--keep-history = {args.keep_history} must be >= 0")
    if args.scheduler is not None and not args.scheduler.startswith(("tcp://", "tls://",
                                                                       "inproc://")):
        problems.append(f"--scheduler {args.scheduler!r}: expected tcp://HOST:PORT")
    plots = Path(args.plots) if args.plots else None
    if plots is not None and (problem := writable_dir_problem(plots)):
        problems.append(f"--plots {plots}: {problem}")
    report_dir = _report_dir(args, problems)
    if report_dir is not None and args.only is not None:
        problems.append("--report reviews a whole campaign; give it without --only")
    if args.out is not None and args.only is None and (
            problem := writable_dir_problem(Path(args.out))):
        problems.append(f"--out {args.out}: {problem}")
    n_before = len(problems)
    overrides = overrides_from_args(args, problems)
    spec = None
    if len(problems) == n_before:
        try:
            spec = load_campaign(args.target, runs=args.runs, seed=args.seed, fsw=args.fsw,
                                 overrides=overrides)
        except ConfigError as exc:
            problems.extend(exc.problems)
    if problems or spec is None:
        raise ConfigError(problems)
    # the baseline's nominal truth against its parameters, before any run
    warnings = preflight_warnings(spec.baseline, args.strict)
    if args.only is not None:
        from dataclasses import replace

        row = run_only(replace(spec, fsw_core=args.fsw_core), args.only)
        if args.json:
            print_json({**row, "warnings": warnings})
        else:
            for k, v in row.items():
                print(f"{k:>40} {v}")
        return EXIT_OK
    out = Path(args.out) if args.out else Path("out") / "campaigns" / spec.name
    try:
        result = api.campaign(spec, out, resume=args.resume, workers=args.workers,
                              progress=not args.quiet, keep_history=args.keep_history,
                              scheduler=args.scheduler, require_success=args.require_success,
                              plots=plots, warnings=warnings, fsw_core=args.fsw_core)
    except api.InputError as exc:  # the output directory refused or not writable
        text = " ".join(exc.as_flags)
        for p in exc.as_flags:
            error(p)
        return EXIT_USAGE if "--out" in text or "--scheduler" in text else EXIT_FAILED
    except KeyboardInterrupt:
        print(f"chute: interrupted; finished chunks are kept: complete with "
              f"`{resume_command(args.argv, out)}`", file=sys.stderr)
        return EXIT_INTERRUPTED
    if report_dir is not None:
        _write_report(report_dir, lambda: write_campaign_report(result.summary, result.out,
                                                                report_dir))
    return _report_campaign(result.summary, args.json)


def _gate_flag_problems(args: argparse.Namespace, problems: list[str]) -> None:
    from sim.campaign.spec import gate_problem

    if args.require_success is not None and (
            problem := gate_problem(args.require_success, "--require-success")):
        problems.append(problem)


def _report_campaign(summary: dict[str, Any], as_json: bool) -> int:
    """Print a campaign's summary (with its gate's verdict when it has one): exit 0, or 1
    when the gate fails."""
    if as_json:
        print_json(summary)
    else:
        _print_campaign_summary(summary)
    if "gate" not in summary or summary["gate"]["passed"]:
        return EXIT_OK
    g = summary["gate"]
    failed = ", ".join(f"{k} {v}" for k, v in g["violated_limits"].items()) or "none"
    reasons = ", ".join(f"{k} {v}" for k, v in g["failures"].items()) or "none"
    need = g["runs_needed_without_failure"]
    enough = ("no number of runs reaches it" if need is None
              else f"without a failure, {need:,} runs reach it")
    if g.get("invalid_draws"):
        enough += f"; {g['invalid_draws']} invalid draw(s) not counted"
    error(f"qualification gate failed: the 95% Wilson lower bound of P(success) "
          f"{g['wilson_low']:.4f} is below the required {g['require_success']:g} "
          f"({summary['successes']} of {summary['runs_counted']} runs counted; {enough}); "
          "limits violated: "
          f"{failed}; failures: {reasons}")
    return EXIT_FAILED


def resume_command(argv: list[str], out: Path) -> str:
    """The command that completes an interrupted campaign: the one typed, with
    ``--resume`` and the output directory made explicit (every option that shaped
    the campaign, ``--runs``, ``--seed``, ``--fsw``, ``--keep-history``, kept as given,
    so the resumed directory's hash matches), shell-quoted."""
    words = list(argv)
    if not any(w == "--out" or w.startswith("--out=") for w in words):
        words += ["--out", str(out)]
    if "--resume" not in words:
        words.append("--resume")
    return shlex.join(["chute", *words])


def _campaign_summary(args: argparse.Namespace) -> int:
    if args.dir is None:
        raise ConfigError("campaign summary: give the campaign's output directory")
    problems: list[str] = []
    _gate_flag_problems(args, problems)
    report_dir = _report_dir(args, problems)
    if problems:
        raise ConfigError(problems)
    try:
        result = api.open_campaign(args.dir, sensitivity=args.sensitivity,
                                   require_success=args.require_success, plots=args.plots)
    except api.InputError as exc:
        raise ConfigError(exc.as_flags) from None
    if report_dir is not None:
        _write_report(report_dir, lambda: write_campaign_report(result.summary, result.out,
                                                                report_dir))
    code = _report_campaign(result.summary, args.json)
    if args.sensitivity and not args.json:
        _print_sensitivity(result.summary["sensitivity"])
    for p in result.summary.get("report_files", []) if not args.json else []:
        print(f"  report: {p}")
    return code


def _print_sensitivity(s: dict[str, Any]) -> None:
    print(f"  sensitivity ({s['estimator']}):")
    for out, r in s["outputs"].items():
        r2 = "-" if r["r2"] is None else f"{r['r2']:.3f}"
        print(f"    {out} (R^2 {r2}, {r['runs']} runs):")
        for e in r["ranking"][:6]:
            lo, hi = e["interval_95"]
            print(f"      {e['input']:<38} {e['share']:6.3f}  [{lo:.3f}, {hi:.3f}]")


def _print_invalid_draws(d: dict[str, Any]) -> None:
    """The invalid draws' reasons, most frequent first (a line each, at most five)."""
    if not d.get("count"):
        return
    print(f"  invalid draws (inputs a model refused; excluded from P(success)): {d['count']}")
    reasons = list(d["reasons"].items())
    for reason, n in reasons[:5]:
        print(f"    {n} x {reason}")
    if len(reasons) > 5:
        print(f"    ... and {len(reasons) - 5} other reason(s) (--json lists them)")


#: How the summary prints each deploy quantity: (label, format, unit).
SUMMARY_FORMATS = {"deploy_velocity_mps": ("deploy velocity", "{:9.1f}", "m/s"),
                   "deploy_altitude_m": ("deploy altitude", "{:9.0f}", "m"),
                   "deploy_mach": ("deploy Mach", "{:9.3f}", "-"),
                   "deploy_dynamic_pressure_pa": ("deploy dynamic pressure", "{:9.1f}", "Pa"),
                   "deploy_heating_ratio": ("deploy heating ratio (Eq 4)", "{:9.4f}", "-")}


def _point_name(point: dict[str, Any]) -> str:
    return ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                     for k, v in point.items())


def _runs_text(g: dict[str, Any]) -> str:
    """"N runs, S successes", naming the invalid draws left out of P(success)."""
    bad = g.get("invalid_draws", {}).get("count", 0)
    if not bad:
        return f"{g['runs']} runs, {g['successes']} successes"
    return (f"{g['runs']} runs ({bad} invalid draw{'s' if bad != 1 else ''}, not counted), "
            f"{g['successes']} of {g['runs_counted']} successes")


def _print_group_line(name: str, g: dict[str, Any]) -> None:
    p = g["success_probability"]
    lo, hi = g["success_interval_95"]
    viol = ", ".join(f"{k} {v}" for k, v in g.get("violations", {}).items() if v)
    print(f"    {name}: {_runs_text(g)}, P = "
          + ("-" if p is None else f"{p:.4f} [{lo:.4f}, {hi:.4f}]")
          + (f"; violations: {viol}" if viol else ""))


def _print_campaign_summary(s: dict[str, Any]) -> None:
    lo, hi = s["success_interval_95"]
    p = s["success_probability"]
    print(f"campaign {s.get('campaign')}: {_runs_text(s)}, P(success) = "
          + ("- (no run counted)" if p is None
             else f"{p:.4f} (95% Wilson [{lo:.4f}, {hi:.4f}])"))
    _print_invalid_draws(s.get("invalid_draws", {}))
    if s.get("model") == "rotating":
        print("  flown over the rotating planet ([entry] model = rotating): deploy speeds "
              "planet-relative, Mach and q of the air")
    if s.get("runs_per_second"):
        print(f"  kernel {s['runs_per_second']:.1f} runs/s over {s['runs_computed']} runs "
              f"(compile {s['compile_seconds']:.1f} s, kernel {s.get('compile_cache', '?')}; "
              "excluded)")
    for note in s.get("compile_cache_notes", []):
        print(f"  note: {note}")
    for w in s.get("warnings", []):
        print(f"  warning: {w}")
    if s.get("gate"):
        g = s["gate"]
        print(f"  qualification gate: 95% Wilson low {g['wilson_low']:.4f} "
              f"{'>=' if g['passed'] else '<'} required {g['require_success']:g}: "
              f"{'passed' if g['passed'] else 'FAILED'}")
    if s.get("deploy_reasons"):
        print("  deploy reasons: " + ", ".join(f"{k} {v}" for k, v in s["deploy_reasons"].items()))
    if s["failures"]:
        print("  failures (each run by its first failing check): "
              + ", ".join(f"{k} {v}" for k, v in s["failures"].items()))
    viol = {k: v for k, v in s.get("violations", {}).items() if v}
    if viol:
        print("  limits violated (a run may violate several): "
              + ", ".join(f"{k} {v}" for k, v in viol.items()))
    points = s.get("per_sweep_point", [])
    if points:
        print(f"  per sweep point ({len(points)}):")
        for g in points:
            _print_group_line(_point_name(g["point"]), g)
    # one atmosphere: its row would repeat "all"
    atms = list(s["per_atmosphere"].items()) if len(s["per_atmosphere"]) > 1 else []
    groups = [("all", s), *atms, *((f"point {i}", g) for i, g in enumerate(points))]
    width = max(len(n) for n, _ in groups)
    for q, (label, fmt, unit) in SUMMARY_FORMATS.items():
        print(f"  {label}, {unit}:")
        rows = [(f"    {name:>{width}} ({g['runs']:>6} runs): ", g) for name, g in groups]
        print(" " * len(rows[0][0]) + " ".join(f"{k:>9}" for k in s["percentiles"][q]))
        for prefix, g in rows:
            print(prefix + " ".join(f"{'-':>9}" if v is None else fmt.format(v)
                                    for v in g["percentiles"][q].values()))
    for k in ("results", "manifest", "summary_path", "histories"):
        if s.get(k):
            print(f"  {k}: {s[k]}")
    for p in s.get("plots", []):
        print(f"  plot: {p}")


def _cmd_configs(args: argparse.Namespace) -> int:
    from chute.configs_doc import configs_markdown

    print(configs_markdown(), end="")
    return EXIT_OK


def _cmd_compile(args: argparse.Namespace) -> int:
    """``compile``: fill the compile cache with every compiled path (sim.campaign.precompile)."""
    from sim.campaign.precompile import precompile
    from sim.jit import cache_dir, cache_notes, cache_problem, caching_enabled

    if not caching_enabled():
        text = ("compile cache off (CHUTE_NO_CACHE is set): compiled code would not be kept, "
                "so nothing was compiled")
        if args.json:
            print_json({"cache": "off", "cache_dir": None, "stages": [], "seconds": 0.0,
                        "notes": [text]})
        else:
            print(f"chute compile: {text}")
        return EXIT_OK
    t = time.perf_counter()

    def shown(r: Any) -> None:
        if not args.json:
            print(f"  {r.name}: {r.seconds:.1f} s (compiled {r.compiled}, loaded {r.loaded})",
                  flush=True)

    if not args.json:
        print(f"chute compile: into {cache_dir()}", flush=True)
    try:
        results = precompile(on_stage=shown)
    except KeyboardInterrupt:  # what was compiled is stored; nothing is half-written
        print("chute: interrupted; the stages finished so far are stored", file=sys.stderr)
        return EXIT_INTERRUPTED
    seconds = time.perf_counter() - t
    problem = cache_problem()
    notes = [*cache_notes(), *([problem] if problem else [])]
    if args.json:
        print_json({"cache": "unavailable" if problem else "on", "cache_dir": str(cache_dir()),
                    "stages": [{"name": r.name, "seconds": r.seconds, "loaded": r.loaded,
                                "compiled": r.compiled} for r in results],
                    "seconds": seconds, "notes": notes})
    else:
        for note in notes:
            print(f"  note: {note}")
        print(f"chute compile: {seconds:.1f} s; {sum(r.compiled for r in results)} compiled, "
              f"{sum(r.loaded for r in results)} loaded")
    return EXIT_OK


def add_parsers(sub: Any) -> None:
    """``paper``, ``atmosphere``, ``trajectory``, ``run``, ``scenario``, ``campaign``,
    ``fsw``, ``aoa-study``, ``configs``, ``compile`` and ``crosscheck`` on the top-level
    subparsers."""

    paper = sub.add_parser("paper", help="reproduce the 1965 note's tables and figures")
    psub = paper.add_subparsers(dest="paper_cmd", required=True, parser_class=Parser)
    t2 = psub.add_parser("table2", help="Kaplan atmospheres: model vs printed Table 2")
    t2.add_argument("--json", action="store_true")
    t2.set_defaults(func=_cmd_paper_table2)
    t1 = psub.add_parser("table1", help="velocity and altitude at 12%% of peak deceleration")
    t1.add_argument("--json", action="store_true")
    t1.set_defaults(func=_cmd_paper_table1)
    e7 = psub.add_parser("eq7", help="both roots of Eq 7")
    e7.add_argument("--ratio", type=finite("--ratio"), required=True,
                    help="a_dep/a_max in (0, 1], e.g. 0.12")
    e7.add_argument("--entry-velocity-fps", type=finite("--entry-velocity-fps"))
    e7.add_argument("--json", action="store_true")
    e7.set_defaults(func=_cmd_paper_eq7)
    for name, text in (("fig1", "density-velocity paths with equal-heating lines"),
                       ("fig2", "maximum deployment velocity against beta")):
        f = psub.add_parser(name, help=text)
        f.add_argument("--out", required=True, help="output directory for the PNG")
        if name == "fig2":
            f.add_argument("--json", action="store_true",
                           help="also print each Kaplan atmosphere's maximum deployment velocity")
        f.set_defaults(func=_cmd_paper_fig)

    atm = sub.add_parser("atmosphere", help="query an atmosphere model")
    atm.add_argument("name", nargs="?", help="atmosphere name (see --list)")
    atm.add_argument("--list", action="store_true", help="list the atmosphere names")
    atm.add_argument("--altitude-m", type=float_list("--altitude-m"),
                     help="geometric altitude(s), m, comma-separated")
    atm.add_argument("--altitude-ft", type=float_list("--altitude-ft"),
                     help="geometric altitude(s), ft, comma-separated")
    atm.add_argument("--json", action="store_true")
    atm.set_defaults(func=_cmd_atmosphere)

    tr = sub.add_parser("trajectory", help="integrate a ballistic entry and report its events")
    tr.add_argument("--atmosphere", default="J")
    tr.add_argument("--vehicle", help="vehicle name in configs/vehicles (default paper_capsule)")
    tr.add_argument("--m-over-cda-slug-ft2", type=finite("--m-over-cda-slug-ft2"))
    tr.add_argument("--entry-angle-deg", type=finite("--entry-angle-deg"), default=-60.0)
    tr.add_argument("--entry-velocity-mps", type=finite("--entry-velocity-mps"))
    tr.add_argument("--entry-velocity-fps", type=finite("--entry-velocity-fps"))
    tr.add_argument("--entry-altitude-m", type=finite("--entry-altitude-m"))
    tr.add_argument("--entry-altitude-ft", type=finite("--entry-altitude-ft"))
    tr.add_argument("--gravity", choices=("inverse_square", "constant", "none"),
                    default="inverse_square")
    tr.add_argument("--flat-planet", action="store_true")
    tr.add_argument("--ratio", type=finite("--ratio"), default=0.12)
    tr.add_argument("--dt-s", type=finite("--dt-s"), default=0.01)
    tr.add_argument("--sample-rate-hz", type=finite("--sample-rate-hz"), default=100.0)
    tr.add_argument("--max-time-s", type=finite("--max-time-s"), default=3600.0)
    tr.add_argument("--json", action="store_true")
    tr.set_defaults(func=_cmd_trajectory)

    rn = sub.add_parser("run", help="one closed-loop run: plant, IMU and flight software")
    add_scenario_args(rn)
    rn.add_argument("--plant", choices=("3dof", "jsbsim"), default="3dof",
                    help="the project's 3-DOF (default) or JSBSim 1.3.3 on the same physics")
    rn.add_argument("--json", action="store_true")
    rn.add_argument("--plot", help="PNG: the deceleration pulse with the trigger's filtered "
                    "value, held peak and threshold; V, h, Mach, q with the limits; the mode")
    rn.add_argument("--history", metavar="FILE", help="per-tick time history, FILE.csv or "
                    "FILE.parquet (time, V, h, flight-path angle, Mach, q, true and sensed "
                    "deceleration, filtered value, held peak, threshold, mode)")
    rn.add_argument("--accel-record", metavar="FILE", help="drive the flight software from a "
                    "measured record instead of the IMU model: FILE.csv or FILE.parquet with "
                    "time_s (the run's clock) and axial_mps2 (positive decelerating), read at "
                    "each tick as the newest sample at or before it")
    rn.add_argument("--fsw-core", choices=("python", "c"), default="python",
                    help="the trigger's code: python (flightsw.trigger, the reference) or c "
                    "(flightsw/c through a compiled call; the same result bit for bit; the "
                    "3-DOF plant only). --json says which flew (fsw_core)")
    rn.add_argument("--accel-record-shift-s", type=finite("--accel-record-shift-s"),
                    default=0.0, metavar="S", help="the run's clock is the record's time_s "
                    "+ S (default 0: t = 0 is the scenario's entry state)")
    rn.set_defaults(func=_cmd_run)

    sc = sub.add_parser("scenario", help="the fault scenarios (docs/flight_software.md) "
                        "with their oracles")
    sc.add_argument("id", help="list, all, or an id (F1..F15, F11-link)")
    sc.add_argument("--json", action="store_true")
    sc.set_defaults(func=_cmd_scenario)

    cp = sub.add_parser("campaign", help="Monte Carlo deployment campaign (or `summary DIR`)")
    cp.add_argument("target", metavar="FILE", help="campaign file or name in configs/campaigns/, "
                    "or `summary`")
    cp.add_argument("dir", nargs="?", default=None, metavar="DIR",
                    help="with `summary`: the campaign's output directory")
    cp.add_argument("--runs", type=int, help="number of runs (overrides the file)")
    cp.add_argument("--seed", type=int, help="root seed (overrides the file)")
    cp.add_argument("--fsw", metavar="FILE", help="fly this flight-software parameter file "
                    "(configs/fsw format, or a name there) instead of the baseline scenario's; "
                    "the manifest and summary record it and its hash")
    add_override_args(cp)
    wg = cp.add_mutually_exclusive_group()
    wg.add_argument("--workers", type=int, help="local threads (default: all cores)")
    wg.add_argument("--scheduler", metavar="URL", help="Dask scheduler, tcp://HOST:PORT")
    cp.add_argument("--out", help="output directory (default out/campaigns/<name>)")
    cp.add_argument("--resume", action="store_true",
                    help="complete an interrupted campaign in --out")
    cp.add_argument("--only", type=int, metavar="I", help="run I alone and print its row")
    cp.add_argument("--keep-history", type=int, default=0, metavar="N",
                    help="store per-tick histories of the first N runs")
    cp.add_argument("--plots", metavar="DIR", help="write the campaign's plots here")
    cp.add_argument("--sensitivity", action="store_true",
                    help="with summary: rank the dispersed inputs by their share of the "
                    "variance of deploy velocity, altitude, Mach and q (95%% bootstrap)")
    cp.add_argument("--require-success", type=float, metavar="P",
                    help="qualification gate: exit 1 when the 95%% Wilson lower bound of "
                    "P(success) is below P, naming the limits that failed (overrides the "
                    "campaign file's require_success; also with summary)")
    cp.add_argument("--report", metavar="DIR", help="write the campaign's review report "
                    "into DIR: report.html (self-contained: success, deploy reasons, deploy "
                    "conditions, sensitivity with --sensitivity, warnings, the inputs' hashes, "
                    "the tool's version) and each figure as PNG and SVG (also with summary)")
    cp.add_argument("--fsw-core", choices=("python", "c"), default="python",
                    help="the trigger's code every run flies: python (flightsw.trigger, the "
                    "reference) or c (flightsw/c through a compiled call; the same rows bit "
                    "for bit); the summary and manifest name it (fsw_core)")
    cp.add_argument("--quiet", action="store_true", help="no progress on stderr")
    cp.add_argument("--json", action="store_true", help="print the summary as JSON")
    cp.set_defaults(func=_cmd_campaign)

    fsw = sub.add_parser("fsw", help="the flight-computer process (--link URL), or the "
                         "parameter table and deploy-ratio design")
    add_fsw_process_args(fsw)
    fsub = fsw.add_subparsers(dest="fsw_cmd", required=False, parser_class=Parser)
    fp = fsub.add_parser("params", help="the parameter table")
    fp.add_argument("--markdown", action="store_true", help="docs/parameters.md")
    fp.add_argument("--json", action="store_true")
    fp.set_defaults(func=_cmd_fsw_params)
    fd = fsub.add_parser("design", help="deploy_ratio from a largest deploy velocity (Eq 7), "
                         "or every mission-dependent parameter from a corridor (--mission)")
    fd.add_argument("--max-deploy-velocity-mps", type=finite("--max-deploy-velocity-mps"))
    fd.add_argument("--mission", metavar="CAMPAIGN", help="a campaign file or name: the "
                    "baseline's vehicle, atmosphere, IMU and [qualification] box, and the "
                    "dispersions (the corridor)")
    fd.add_argument("--runs", type=int, help="corridor runs (default: the campaign's)")
    fd.add_argument("--seed", type=int, help="root seed (default: the campaign's)")
    fd.add_argument("--out", metavar="PARAMS.toml", help="where --mission writes the set")
    fd.add_argument("--plot", metavar="PNG", help="with --mission: the sensitivity plot of the "
                    "verification campaign")
    fd.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                    help="with --mission: set a key of the mission's baseline scenario "
                    "(SECTION.KEY, e.g. qualification.min_altitude_km=3) or a dispersion's "
                    "parameter (dispersions.KEY.PARAM, e.g. "
                    "dispersions.entry_flight_path_angle_deg.std=0.2) for the design and its "
                    "verification, as `chute campaign --set` does; repeatable")
    fd.set_defaults(vehicle=None, entry_altitude_m=None, entry_altitude_ft=None)
    fd.add_argument("--preliminary", action="store_true",
                    help="with --mission: allow fewer runs than the 3-sigma tails need and "
                    "write the set as a draft, marked not qualified")
    fd.add_argument("--compare", action="store_true",
                    help="with --mission: design and verify the mission with each backup "
                    "choice alone (entry_timer, peak_timer, sensed_velocity) on the same runs, "
                    "and the widest flight-path-angle 3-sigma each qualifies (--json: "
                    "comparison)")
    fd.add_argument("--no-alternatives", action="store_true",
                    help="with --mission: when the design is refused, do not search the "
                    "mission's knobs (floor, Mach and q ceilings, entry-angle and speed "
                    "3-sigma) for the nearest values that qualify (the search flies about "
                    "seven designs per knob)")
    fd.add_argument("--report", metavar="DIR", help="with --mission: write the design-review "
                    "report into DIR: report.html (self-contained: parameters with their "
                    "rationale, margins at the 3-sigma tails, sensitivity, deploy reasons, "
                    "warnings, the inputs' hashes, the tool's version) and each figure as PNG "
                    "and SVG; written for a refused design too")
    fd.add_argument("--entry-velocity-mps", type=finite("--entry-velocity-mps"),
                    default=7620.0)
    fd.add_argument("--entry-velocity-uncertainty",
                    type=finite("--entry-velocity-uncertainty"), default=0.0)
    fd.add_argument("--aoa-bias", type=finite("--aoa-bias"), default=0.02)
    fd.add_argument("--json", action="store_true")
    fd.set_defaults(func=_cmd_fsw_design)
    ao = sub.add_parser("aoa-study", help="6-DOF (JSBSim): what an axial accelerometer reads "
                        "through an oscillating entry")
    ao.add_argument("--amplitudes-deg", type=float_list("--amplitudes-deg"),
                    default=[0.0, 10.0, 20.0, 30.0])
    ao.add_argument("--json", action="store_true")
    ao.add_argument("--plot", help="PNG: angle of attack and reading / true drag")
    ao.set_defaults(func=_cmd_aoa_study)
    cf = sub.add_parser("configs", help="the config files' keys (docs/configs.md)")
    cf.add_argument("--markdown", action="store_true", help="print docs/configs.md")
    cf.set_defaults(func=_cmd_configs)

    co = sub.add_parser("compile", help="compile every compiled path into the on-disk cache "
                        "ahead of time (make install runs it), so a first command loads it")
    co.add_argument("--json", action="store_true")
    co.set_defaults(func=_cmd_compile)

    xc = sub.add_parser("crosscheck", help="the 3-DOF simulator against JSBSim, same physics")
    xc.add_argument("backend", choices=("jsbsim",))
    xc.add_argument("--rotating", action="store_true",
                    help="the rotating-planet equations (with and without J2) against JSBSim "
                    "over the same rotating sphere, on the example missions' entries")
    xc.add_argument("--json", action="store_true")
    xc.set_defaults(func=_cmd_crosscheck)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser: every command group's ``add_parsers`` (for the docs and tests)."""
    from chute import flown_cli, gas_cli, hil_cli

    p = Parser(prog="chute", description="Parachute deployment trigger: simulator and tools.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    add_parsers(sub)
    hil_cli.add_parsers(sub)
    gas_cli.add_parsers(sub)
    flown_cli.add_parsers(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    # the command as typed, for the hints that repeat it (a campaign's resume)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        with INTERRUPT.installed():
            return int(args.func(args))
    except ConfigError as exc:
        error(str(exc))
        return EXIT_USAGE
    except BuildError as exc:  # the C trigger asked for, and no compiler could build it
        error(str(exc))
        return EXIT_FAILED
    except KeyboardInterrupt:
        # one that landed outside a command's own handlers (while it printed, say): exit
        # 130 as they do, not Python's death by SIGINT with a traceback
        print("chute: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # the reader went away (`chute ... | head`): no traceback; stdout to devnull so the
        # interpreter's final flush does not raise again
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_FAILED


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

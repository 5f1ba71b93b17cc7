"""``chute fsw --link``, ``chute simulate``, ``chute sil``, ``chute replay``, ``chute tlog``.

The only importer of :mod:`hil`. Exit codes as in :mod:`chute.cli`: 0 ok, 1 a
run or a comparison failed, 2 bad usage, a bad link, key file, log or
parameter (every problem named, nothing half-written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from chute import api
from chute.contract import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    Parser,
    add_scenario_args,
    bounded,
    history_target,
    output_file,
    plot_target,
    positive,
    preflight_warnings,
    print_json,
    print_run,
    scenario_from_args,
    write_outputs,
)
from sim.config import ConfigError

DEFAULT_GCS = "udpout:127.0.0.1:14550"
#: --speed of a real-time clock (fsw, simulate): a 100 Hz loop at 1000x is 10 us a tick,
#: already beyond what a Python process keeps; below 0.01x a run outlasts any test.
CLOCK_SPEEDS = (0.01, 1000.0)
#: --speed of a replay: up to a million times the log's real time (a 1 h log in 4 ms).
REPLAY_SPEEDS = (0.01, 1.0e6)


def _check_link(url: str, option: str, problems: list[str]) -> None:
    from hil.links import LinkError, parse_link

    try:
        parse_link(url, option)
    except LinkError as exc:
        problems.append(str(exc))


def _key(path: str | None, problems: list[str]) -> bytes | None:
    from hil.mavlink import MavlinkConfigError, load_signing_key

    if path is None:
        return None
    try:
        return load_signing_key(path)
    except MavlinkConfigError as exc:
        problems.append(str(exc))
        return None


def _check_tlog_target(path: str | None, overwrite: bool, problems: list[str]) -> None:
    from hil.tlog import tlog_target_problem

    if path is None:
        return
    p = Path(path)
    if problem := tlog_target_problem(p, overwrite):
        problems.append(f"--tlog {p}: {problem}")
    else:
        output_file(p, "--tlog", problems)


def _add_tlog_args(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--tlog", metavar="FILE", help=f"{what} (an existing file is refused: a "
                   "log is a flight's only record)")
    p.add_argument("--overwrite-tlog", action="store_true",
                   help="replace an existing --tlog file")


def _warn_log_failures(failures: dict[str, Any] | None, path: str) -> None:
    if failures and failures.get("write_failures"):
        print(f"chute: warning: --tlog {path}: {failures['write_failures']} write(s) failed "
              f"({failures['error']}), {failures['records_lost']} record(s) lost; the flight "
              "went on", file=sys.stderr)


# ------------------------------------------------------------------ fsw


def add_fsw_process_args(p: argparse.ArgumentParser) -> None:
    """The flight-computer process options on the ``chute fsw`` parser."""
    p.add_argument("--link", metavar="URL", help="simulator / sensor link (udpin:HOST:PORT, "
                   "udpout:..., tcp:..., tcpin:..., /dev/DEVICE[:BAUD], pty:PATH)")
    p.add_argument("--gcs", metavar="URL", default=DEFAULT_GCS,
                   help=f"ground-station link (default {DEFAULT_GCS})")
    p.add_argument("--params", metavar="FILE", help="flight-software parameter file "
                   "(configs/fsw format or a name there; default: the table defaults)")
    _add_tlog_args(p, "log every message in both directions")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing key (32 raw bytes or 64 hex characters)")
    p.add_argument("--real-time", action="store_true",
                   help="hardware-in-the-loop: step on this computer's monotonic clock")
    p.add_argument("--speed", type=bounded("--speed", *CLOCK_SPEEDS), default=1.0,
                   help="real time: run the clock this many times faster than the wall "
                   f"(tests; default 1; allowed [{CLOCK_SPEEDS[0]:g}, {CLOCK_SPEEDS[1]:g}])")
    p.add_argument("--clock-from-boot", action="store_true",
                   help="real time: start the clock at start-up, not at the first sensor frame "
                   "(the watchdog then also covers a sensor that never speaks)")
    p.add_argument("--watchdog-s", type=bounded("--watchdog-s", 0.001, 3600.0, "s"),
                   default=0.2, help="real time: sensor watchdog, s (default 0.2)")
    p.add_argument("--max-advance-s", type=bounded("--max-advance-s", 0.001, 3600.0, "s"),
                   help="lockstep: the most one sensor frame may advance the clock; a frame "
                   "stamped further ahead is refused (CLOCK_JUMP event, counted) "
                   "(default 1 s: hil.flight_computer.DEFAULT_MAX_ADVANCE_S)")
    p.add_argument("--record-readout", action="store_true",
                   help="keep the trigger's readout of every tick (raw, filtered, held peak, "
                   "threshold, mode) in the --json report's 'readout' (what chute sil "
                   "--history and --plot show)")
    p.add_argument("--core", choices=("python", "c"), default="python",
                   help="the trigger's code: python (flightsw.trigger, the reference) or c "
                   "(flightsw/c, built with the system C compiler; bit-equal to the "
                   "reference, docs/flight_software.md)")
    p.add_argument("--system-id", type=int, default=1, help="MAVLink system id (default 1)")
    p.add_argument("--sim-system", type=int, action="append", metavar="ID",
                   help="the sensor link accepts packets only from this source system, the "
                   "simulator (repeatable; default 200)")
    p.add_argument("--gcs-system", type=int, action="append", metavar="ID",
                   help="the ground link accepts packets only from this source system, the "
                   "ground station (repeatable; default 255)")
    p.add_argument("--allow-system", type=int, action="append", metavar="ID",
                   help="accept packets from this source system on both links (repeatable; "
                   "replaces --sim-system and --gcs-system, which keep each link to its "
                   "own peer)")
    p.add_argument("--max-run-s", type=positive("--max-run-s"),
                   help="stop after this long (default: until SIGINT or SIGTERM)")
    p.add_argument("--json", action="store_true", help="print the report as JSON at exit")
    p.set_defaults(func=_cmd_fsw_process)


def _cmd_fsw_process(args: argparse.Namespace) -> int:
    from flightsw.parameters import ParameterError
    from hil.fc_process import FcOptions, run_flight_computer
    from hil.flight_computer import FlightComputer, named_report
    from hil.links import LinkError, open_link
    from hil.tlog import TlogError, TlogWriter
    from sim.fsw_config import load_fsw_values

    if args.link is None:
        raise ConfigError("chute fsw: give --link URL to run the flight computer, or a "
                          "subcommand (params, design)")
    problems: list[str] = []
    _check_link(args.link, "--link", problems)
    _check_link(args.gcs, "--gcs", problems)
    key = _key(args.signing_key, problems)
    _check_tlog_target(args.tlog, args.overwrite_tlog, problems)
    if not 1 <= args.system_id <= 255:
        problems.append(f"--system-id = {args.system_id} is out of range; allowed [1, 255]")
    for option in ("--sim-system", "--gcs-system", "--allow-system"):
        for s in getattr(args, option[2:].replace("-", "_")) or []:
            if not 1 <= s <= 255:
                problems.append(f"{option} = {s} is out of range; allowed [1, 255]")
    if args.allow_system and (args.sim_system or args.gcs_system):
        problems.append("--allow-system sets both links' sources; give it or --sim-system / "
                        "--gcs-system, not both")
    values: dict[str, Any] = {}
    if args.params:
        try:
            values = load_fsw_values(args.params)
        except ConfigError as exc:
            problems.extend(exc.problems)
    core = None
    if not problems:
        try:
            core = FlightComputer(values, lockstep=not args.real_time,
                                  system_id=args.system_id, watchdog_s=args.watchdog_s,
                                  record_readout=args.record_readout, core=args.core,
                                  **({} if args.max_advance_s is None else
                                     {"max_advance_s": args.max_advance_s}))
        except ParameterError as exc:
            problems.extend(exc.problems)
    if problems or core is None:
        raise ConfigError(problems)
    options = FcOptions(real_time=args.real_time, signing_key=key,
                        max_run_s=args.max_run_s or 0.0, speed=args.speed,
                        start_clock_at_boot=args.clock_from_boot)
    if args.allow_system:
        options.allowed_systems = frozenset(args.allow_system)
    if args.sim_system:
        options.sim_systems = frozenset(args.sim_system)
    if args.gcs_system:
        options.gcs_systems = frozenset(args.gcs_system)
    links = []
    try:
        sim_link = open_link(args.link, "--link")
        links.append(sim_link)
        gcs_link = open_link(args.gcs, "--gcs")
        links.append(gcs_link)
        tlog = TlogWriter(args.tlog, args.overwrite_tlog) if args.tlog else None
    except (LinkError, TlogError) as exc:
        for link in links:
            link.close()
        raise ConfigError(str(exc)) from None
    try:
        report = run_flight_computer(core, sim_link, gcs_link, options, tlog)
    finally:
        for link in links:
            link.close()
    _warn_log_failures(report.get("tlog_failures"), args.tlog)
    if args.json:
        print_json(named_report(report, core.params.sample_rate_hz))
    else:
        print(f"chute fsw: {report['counters']['steps']} steps, deploy tick "
              f"{report['deploy_tick']}, {len(report['event_log'])} event rows", file=sys.stderr)
    return EXIT_OK


# ------------------------------------------------------------ simulate


def _cmd_simulate(args: argparse.Namespace) -> int:
    from hil.endpoint import Endpoint
    from hil.links import LinkError, open_link
    from hil.mavlink import (
        FC_SYSTEM_ID,
        SIM_COMPONENT_ID,
        SIM_SYSTEM_ID,
        AllowList,
        Codec,
        SigningState,
    )
    from hil.sil import SIM_ACCEPTS
    from hil.simulator import LockstepError, SimOptions, simulate
    from hil.tlog import TlogError, TlogWriter

    problems: list[str] = []
    _check_link(args.link, "--link", problems)
    if args.gcs:
        _check_link(args.gcs, "--gcs", problems)
    key = _key(args.signing_key, problems)
    _check_tlog_target(args.tlog, args.overwrite_tlog, problems)
    scenario = scenario_from_args(args, problems)
    from sim.closedloop.scenario import planar_only_problem

    if scenario is not None and (problem := planar_only_problem(scenario, "chute simulate")):
        problems.append(problem)
    if problems or scenario is None:
        raise ConfigError(problems)
    warnings = preflight_warnings(scenario, args.strict)
    try:
        link = open_link(args.link, "--link")
    except LinkError as exc:
        raise ConfigError(str(exc)) from None
    tlog = None
    clock = {"us": 0}
    try:
        try:
            tlog = TlogWriter(args.tlog, args.overwrite_tlog) if args.tlog else None
        except TlogError as exc:
            raise ConfigError(str(exc)) from None
        import time

        base = int(time.time() * 1e6)
        stamp = (lambda: int(time.time() * 1e6)) if args.real_time else (
            lambda: base + clock["us"])
        # one signing state for both links (what one accepted, the other refuses)
        signing = SigningState(key) if key is not None else None
        ep = Endpoint(link, Codec(SIM_SYSTEM_ID, SIM_COMPONENT_ID, signing=signing),
                      AllowList(SIM_ACCEPTS, frozenset({FC_SYSTEM_ID})), tlog, stamp)

        def on_clock(t_us: int) -> None:
            clock["us"] = max(clock["us"], t_us)

        ground = None
        if args.gcs:
            try:
                gcs_link = open_link(args.gcs, "--gcs")
            except LinkError as exc:
                raise ConfigError(str(exc)) from None
            ground = Endpoint(gcs_link, Codec(SIM_SYSTEM_ID, SIM_COMPONENT_ID, link_id=1,
                                              signing=signing))
        try:
            result = simulate(scenario, ep, SimOptions(real_time=args.real_time,
                                                       speed=args.speed), on_clock, ground)
        except LockstepError as exc:
            print(f"chute simulate: {exc}", file=sys.stderr)
            return EXIT_FAILED
        finally:
            if ground is not None:
                ground.link.close()
    finally:
        link.close()
        if tlog is not None:
            tlog.close()
            _warn_log_failures(tlog.failure_report(), args.tlog)
    out = result.outcome
    rate = scenario.fsw.sample_rate_hz
    d = {"scenario": scenario.name, "deployed": out.deploy_tick >= 0,
         "deploy_tick": out.deploy_tick if out.deploy_tick >= 0 else None,
         "deploy_time_s": out.deploy_tick / rate if out.deploy_tick >= 0 else None,
         "deploy_velocity_mps": out.deploy_velocity_mps if out.deploy_tick >= 0 else None,
         "deploy_altitude_m": out.deploy_altitude_m if out.deploy_tick >= 0 else None,
         "ticks": out.last_tick + 1, "simulator": result.stats.as_dict(), "link": result.link,
         "overrides": list(scenario.overrides), "warnings": warnings}
    if args.json:
        print_json(d)
    else:
        print(f"chute simulate: {d['ticks']} ticks, deploy tick {d['deploy_tick']}, "
              f"{result.stats.resends} re-sends, {result.stats.wall_s:.2f} s wall")
    return EXIT_OK if out.deploy_tick >= 0 else EXIT_FAILED


# ------------------------------------------------------------------ sil


def _cmd_sil(args: argparse.Namespace) -> int:
    from hil.netem import parse_impairment
    from hil.sil import SilError

    problems: list[str] = []
    _check_link(args.gcs, "--gcs", problems)
    _key(args.signing_key, problems)
    _check_tlog_target(args.tlog, args.overwrite_tlog, problems)
    if args.telemetry_faults is not None:
        try:
            parse_impairment(args.telemetry_faults)  # named here by its flag, flown by api.sil
        except ValueError as exc:
            problems.append(str(exc))
    plot = plot_target(args.plot, problems)
    history = history_target(args.history, problems)
    scenario = scenario_from_args(args, problems)
    from sim.closedloop.scenario import planar_only_problem

    if scenario is not None and (problem := planar_only_problem(scenario, "chute sil")):
        problems.append(problem)
    if problems or scenario is None:
        raise ConfigError(problems)
    warnings = preflight_warnings(scenario, args.strict)
    try:
        flight = api.sil(scenario, tlog=args.tlog, overwrite_tlog=args.overwrite_tlog,
                         signing_key=args.signing_key, gcs=args.gcs,
                         telemetry_faults=args.telemetry_faults,
                         history=plot is not None or history is not None, warnings=warnings,
                         fsw_core=args.fsw_core)
    except SilError as exc:
        print(f"chute sil: {exc}", file=sys.stderr)
        return EXIT_FAILED
    result, record = flight.run, flight.result["sil"]
    _warn_log_failures(record.get("tlog_failures"), args.tlog)
    write_outputs(result, plot, history, source="SIL")
    if args.json:
        print_json(flight.result)
    else:
        print_run(result)
        s = record["simulator"]
        print(f"  sil: {s['ticks']} ticks in {s['wall_s']:.2f} s wall "
              f"({s['ticks'] / scenario.fsw.sample_rate_hz / max(s['wall_s'], 1e-9):.0f}x real "
              f"time), {s['resends']} re-sends, {s['duplicate_replies']} duplicate replies")
        if "ground" in record:
            g = record["ground"]
            print(f"  ground: {g['packets']} packets, {g['sequence_gaps']} gaps, "
                  f"{g['packets_lost']} lost")
    return EXIT_OK if result.deployed and result.passed else EXIT_FAILED


# --------------------------------------------------------------- replay


def _cmd_replay(args: argparse.Namespace) -> int:
    from hil.links import LinkError, open_link
    from hil.replay import restream
    from hil.tlog import TlogError

    problems: list[str] = []
    if args.to:
        _check_link(args.to, "--to", problems)
    if problems:
        raise ConfigError(problems)
    try:
        if args.to:
            try:
                link = open_link(args.to, "--to")
            except LinkError as exc:
                raise ConfigError(str(exc)) from None
            if not link.has_peer():
                print(f"chute: re-stream waits for a peer on {link.url} (Ctrl-C to stop)",
                      file=sys.stderr)
            try:
                rep = restream(args.log, link, args.speed or 1.0)
            except KeyboardInterrupt:
                print("chute: re-stream interrupted", file=sys.stderr)
                return EXIT_INTERRUPTED
            finally:
                link.close()
            if args.json:
                print_json(rep.as_dict())
            else:
                print(f"re-streamed {rep.packets} packets of a {rep.log_duration_s:.2f} s log in "
                      f"{rep.wall_s:.2f} s at {rep.speed:g}x; late by at most "
                      f"{rep.max_late_ms:.2f} ms (mean {rep.mean_late_ms:.3f} ms)")
                if rep.send_failures:
                    print(f"  {rep.send_failures} of them the link could not send")
                for n in rep.notes:
                    print(f"  note: {n}")
            return EXIT_OK
        report = api.replay(args.log, speed=args.speed, core=args.core)
    except TlogError as exc:
        raise ConfigError(str(exc)) from None
    except api.InputError as exc:
        raise ConfigError(exc.as_flags) from None
    if args.json:
        print_json(report)
    else:
        print(f"replayed {report['inbound']} inbound messages of {report['records']} records "
              f"({report['mode']}); compared {report['outputs_compared']} outputs; deploy tick "
              f"{report['deploy_tick']}")
        for n in report["notes"]:
            print(f"  note: {n}")
        if report["identical"]:
            print("  identical: every output equals the logged one")
        else:
            d = report["first_difference"] or {}
            print(f"  FIRST DIFFERENCE at tick {d.get('tick')} (record {d.get('record')}): "
                  f"{d.get('message')}.{d.get('field')} logged {d.get('logged')!r}, replayed "
                  f"{d.get('replayed')!r}")
    return EXIT_OK if report["identical"] else EXIT_FAILED


def _cmd_tlog_export(args: argparse.Namespace) -> int:
    from hil.tlog import TlogError, TlogReadResult, tlog_table
    from sim.files import OutputWriteError, table_format_problem, write_table_atomic

    problems: list[str] = []
    out = Path(args.out)
    if problem := table_format_problem(out):
        problems.append(f"--out {out}: {problem}")
    else:
        output_file(out, "--out", problems)
    if problems:
        raise ConfigError(problems)
    res = TlogReadResult()
    try:
        table = tlog_table(args.log, res)
    except TlogError as exc:
        raise ConfigError(str(exc)) from None
    try:
        write_table_atomic(out, table)
    except OutputWriteError as exc:
        raise ConfigError(f"--out {out}: {exc}") from None
    rows = len(table["record"])
    d = {"log": args.log, "out": str(out), "rows": rows, "columns": list(table),
         "bad_records": res.bad_records, "skipped_bytes": res.skipped_bytes}
    if args.json:
        print_json(d)
    else:
        print(f"{out}: {rows} messages, {len(table)} columns"
              + (f"; {res.bad_records} damaged stretches skipped" if res.bad_records else ""))
    return EXIT_OK


def _cmd_tlog_summary(args: argparse.Namespace) -> int:
    from hil.replay import tlog_summary
    from hil.tlog import TlogError

    try:
        s = tlog_summary(args.log)
    except TlogError as exc:
        raise ConfigError(str(exc)) from None
    if args.json:
        print_json(s)
        return EXIT_OK
    print(f"{s['log']}: {s['records']} records over {s['duration_s']:.2f} s from "
          f"{', '.join(s['sources'])}")
    for n in s["notes"]:
        print(f"  note: {n}")
    for k, v in s["counts"].items():
        print(f"  {k:<24} {v}")
    print(f"  sequence gaps {s['sequence_gaps']} ({s['packets_lost']} packets lost); "
          f"stamp gaps over 1 s: {len(s['time_gaps_over_1s'])}")
    print(f"  events ({len(s['events'])}):")
    for e in s["events"]:
        print(f"    {e['t_s']:9.3f} s  sev {e['severity']}  {e['text']}")
    return EXIT_OK


def add_parsers(sub: Any) -> None:
    """``simulate``, ``sil``, ``replay`` and ``tlog`` on the top-level subparsers."""
    sm = sub.add_parser("simulate", help="the simulator process: plant and IMU over MAVLink")
    sm.add_argument("--link", required=True, metavar="URL", help="the flight computer's link")
    add_scenario_args(sm)
    sm.add_argument("--gcs", metavar="URL", help="send the truth (TRUE_V, TRUE_ALT, TRUE_DECEL "
                    "at 10 Hz, a HEARTBEAT at 1 Hz, system 200) to a ground station too")
    _add_tlog_args(sm, "log every message the simulator sends and accepts")
    sm.add_argument("--signing-key", metavar="FILE")
    sm.add_argument("--real-time", action="store_true",
                    help="HIL: pace frames by the wall clock, do not wait for replies")
    sm.add_argument("--speed", type=bounded("--speed", *CLOCK_SPEEDS), default=1.0,
                    help="real time: wall-clock multiple (default 1)")
    sm.add_argument("--json", action="store_true")
    sm.set_defaults(func=_cmd_simulate)

    si = sub.add_parser("sil", help="software-in-the-loop: chute fsw and the simulator on "
                        "loopback, lockstep")
    add_scenario_args(si)
    si.add_argument("--gcs", metavar="URL", default=DEFAULT_GCS,
                    help=f"the flight computer's ground link (default {DEFAULT_GCS})")
    _add_tlog_args(si, "the flight computer's log")
    si.add_argument("--signing-key", metavar="FILE")
    si.add_argument("--telemetry-faults", metavar="SPEC", nargs="?", const="",
                    help="F14: bursty loss and reordering toward a ground monitor "
                    "(p_good_to_bad=,p_bad_to_good=,loss_in_bad=,reorder=,seed=)")
    si.add_argument("--plot", metavar="PNG", help="the run figure, as chute run --plot draws "
                    "it (the trigger's side from the flight computer's per-tick readout)")
    si.add_argument("--history", metavar="FILE", help="per-tick time history, FILE.csv or "
                    "FILE.parquet, as chute run --history writes it")
    si.add_argument("--fsw-core", choices=("python", "c"), default="python",
                    help="the flight computer's trigger code (chute fsw --core): python "
                    "(the reference) or c (flightsw/c)")
    si.add_argument("--json", action="store_true")
    si.set_defaults(func=_cmd_sil)

    rp = sub.add_parser("replay", help="replay a .tlog into a fresh flight computer (or "
                        "--to a ground station)")
    rp.add_argument("log", metavar="LOG.tlog")
    rp.add_argument("--to", metavar="URL", help="re-stream the log to this link")
    rp.add_argument("--speed", type=bounded("--speed", *REPLAY_SPEEDS),
                    help="multiple of the log's real time (re-stream default 1; compare "
                    "default: as fast as possible)")
    rp.add_argument("--core", choices=("python", "c"), default="python",
                    help="compare: the fresh flight computer's trigger code (python, the "
                    "reference, or c, flightsw/c); a log either wrote replays identically")
    rp.add_argument("--json", action="store_true")
    rp.set_defaults(func=_cmd_replay)

    tl = sub.add_parser("tlog", help="telemetry-log tools")
    tsub = tl.add_subparsers(dest="tlog_cmd", required=True, parser_class=Parser)
    te = tsub.add_parser("export", help="one row per message with its decoded fields, as CSV "
                         "or Parquet")
    te.add_argument("log", metavar="LOG.tlog")
    te.add_argument("--out", required=True, metavar="FILE", help="FILE.csv or FILE.parquet")
    te.add_argument("--json", action="store_true", help="print what was written as JSON")
    te.set_defaults(func=_cmd_tlog_export)
    ts = tsub.add_parser("summary", help="message counts, duration, gaps and events")
    ts.add_argument("log", metavar="LOG.tlog")
    ts.add_argument("--json", action="store_true")
    ts.set_defaults(func=_cmd_tlog_summary)

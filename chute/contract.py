"""The command line's contract, in one place: exit codes, the shared option parsers,
the one JSON printer, the run printer and campaign progress.

Every command group (:mod:`chute.cli`, :mod:`chute.hil_cli`, :mod:`chute.gas_cli`)
exposes ``add_parsers(sub)`` and takes everything shared from here.

Exit codes: :data:`EXIT_OK` 0 ok, :data:`EXIT_FAILED` 1 a check or run failed,
:data:`EXIT_USAGE` 2 bad usage or bad config (every problem named, nothing
written), 130 interrupted.

``--json`` output is strict JSON (RFC 8259) everywhere: a NaN or an infinity,
which JSON cannot spell, is printed as ``null`` (:func:`json_safe`).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from sim.config import ConfigError

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class InterruptLatch:
    """SIGINT that cannot be lost: the interrupt is remembered as well as raised.

    Python raises ``KeyboardInterrupt`` wherever the main thread is when the signal
    lands. Inside a finalizer (numba's LLVM objects are freed by ``__del__``) the
    interpreter prints "Exception ignored" and goes on, so a command would finish and
    write what the user interrupted. The latch keeps the interrupt: :meth:`check`
    raises it again at the next commit point (before an output is written, at each
    campaign progress report), and the swallowed one is not printed as a traceback.
    """

    def __init__(self) -> None:
        self.requested = False
        self._unraisable: Any = None

    @contextlib.contextmanager
    def installed(self) -> Iterator[None]:
        """Take over SIGINT and the unraisable-exception hook for the block, then put
        back what was there (a command run in-process, by a test, leaves no trace).
        Off the main thread, where signals cannot be handled, the block runs as is."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        self.requested = False
        previous = signal.signal(signal.SIGINT, self._on_signal)
        self._unraisable = sys.unraisablehook
        sys.unraisablehook = self._on_unraisable
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)
            sys.unraisablehook = self._unraisable
            self.requested = False

    def _on_signal(self, signum: int, frame: Any) -> None:
        self.requested = True
        raise KeyboardInterrupt

    def _on_unraisable(self, unraisable: Any) -> None:
        # the latch holds it: check() raises it where it can be handled
        if not (self.requested and unraisable.exc_type is KeyboardInterrupt):
            self._unraisable(unraisable)

    def check(self) -> None:
        """Raise ``KeyboardInterrupt`` if an interrupt arrived and was swallowed."""
        if self.requested:
            raise KeyboardInterrupt


#: the process's one latch, installed by :func:`chute.cli.main`
INTERRUPT = InterruptLatch()


class Parser(argparse.ArgumentParser):
    """argparse that reports usage errors with exit code 2 and the valid choices.

    A text option or argument given as an empty (or blank) string is a usage error:
    ``--out ""`` would otherwise write into the working directory and ``--fault ""``
    silently add nothing. Every such option is named at once. An option whose
    ``const`` is ``""`` (a bare flag meaning "the defaults") may be empty.
    """

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")

    def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
        ns, extra = super().parse_known_args(args, namespace)
        empty = []
        for a in self._actions:
            value = getattr(ns, a.dest, None)
            # a repeatable option (--set) holds a list: any empty item is empty
            items = value if isinstance(value, list) and value is not a.default else [value]
            if (a.type is None and any(isinstance(v, str) and not v.strip() for v in items)
                    and value != a.default and a.const != ""):
                empty.append(a.option_strings[0] if a.option_strings else (a.metavar or a.dest))
        if empty:
            self.error(", ".join(empty) + (" is" if len(empty) == 1 else " are")
                       + " empty; give a value")
        return ns, extra


def finite(name: str) -> Callable[[str], float]:
    """An argparse type: a finite float (the error names the option)."""
    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r} is not a number") from None
        if not math.isfinite(x):
            raise argparse.ArgumentTypeError(f"{name} = {text!r} is not finite")
        return x

    return parse


def positive(name: str) -> Callable[[str], float]:
    """An argparse type: a positive, finite float."""
    single = finite(name)

    def parse(text: str) -> float:
        x = single(text)
        if not x > 0:
            raise argparse.ArgumentTypeError(f"{name} = {text!r} must be positive and finite")
        return x

    return parse


def bounded(name: str, low: float, high: float, unit: str = "") -> Callable[[str], float]:
    """An argparse type: a finite float in [low, high] (the error names the option, the
    range and the unit)."""
    single = finite(name)
    suffix = f" {unit}" if unit else ""

    def parse(text: str) -> float:
        x = single(text)
        if not low <= x <= high:
            raise argparse.ArgumentTypeError(
                f"{name} = {text!r}{suffix} is out of range; allowed [{low:g}, {high:g}]{suffix}")
        return x

    return parse


def float_list(name: str) -> Callable[[str], list[float]]:
    """An argparse type: comma-separated finite floats."""
    single = finite(name)

    def parse(text: str) -> list[float]:
        values = [single(t) for t in text.split(",") if t.strip()]
        if not values:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: give at least one number")
        return values

    return parse


def json_safe(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by None and numpy scalars and arrays
    made plain (what :func:`print_json` prints)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if hasattr(obj, "tolist") and hasattr(obj, "dtype"):  # numpy scalar or array
        return json_safe(obj.tolist())
    return obj


def print_json(obj: Any) -> None:
    """Print ``obj`` as strict, indented JSON on stdout (NaN and infinities as null)."""
    print(json.dumps(json_safe(obj), indent=2, allow_nan=False))


def error(message: str) -> None:
    """A one-line error on stderr, as every command prints it."""
    print(f"chute: error: {message}", file=sys.stderr)


def check_out_dir(path: Path) -> None:
    """An ``--out`` directory must be a directory (if it exists) that can be written."""
    if problem := writable_dir_problem(path):
        raise ConfigError(f"--out {path}: {problem}")


def writable_file_problem(path: Path) -> str:
    """Why ``path`` cannot be written ("" if it can), found by trying: an existing file is
    opened for appending (its bytes untouched), a new one created and removed. Permission
    bits alone do not tell (root ignores them; /proc and read-only mounts refuse anyway)."""
    try:
        if path.exists():
            with open(path, "ab"):
                pass
        else:
            with open(path, "xb"):
                pass
            path.unlink()
    except OSError as exc:
        return exc.strerror or str(exc)
    return ""


def writable_dir_problem(path: Path) -> str:
    """Why files cannot be made in directory ``path`` ("" if they can): it, or the
    nearest ancestor that exists (``--out`` makes the rest), must be a directory where a
    probe file can be created and removed."""
    import tempfile

    p = path
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    if not p.is_dir():
        return (f"{p} is not a directory" if p != path else "exists and is not a directory")
    try:
        fd, probe = tempfile.mkstemp(dir=p, prefix=".chute-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        return f"cannot write in {p}: {exc.strerror or exc}"
    return ""


def plot_target(path: str | None, problems: list[str], option: str = "--plot") -> Path | None:
    """A PNG path, checked (problems appended); None when not asked for."""
    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() != ".png":
        problems.append(f"{option} {p}: the file name must end in .png")
    else:
        output_file(p, option, problems)
    return p


def output_file(p: Path, option: str, problems: list[str]) -> None:
    """An output file's path, checked (problems appended): not a directory nor anything
    else that is not a regular file (a FIFO would block the writer until a reader came),
    in one that exists, and writable (:func:`writable_file_problem`)."""
    if p.is_dir():
        problems.append(f"{option} {p}: is a directory")
    elif p.exists() and not p.is_file():
        problems.append(f"{option} {p}: is not a regular file (a FIFO, device or socket)")
    elif not p.parent.is_dir():
        problems.append(f"{option} {p}: directory {p.parent} does not exist")
    elif problem := writable_file_problem(p):
        problems.append(f"{option} {p}: cannot write: {problem}")


def history_target(path: str | None, problems: list[str]) -> Path | None:
    """A ``--history`` file: ``*.csv`` or ``*.parquet`` that can be written (problems
    appended)."""
    from sim.files import table_format_problem

    if path is None:
        return None
    p = Path(path)
    if problem := table_format_problem(p):
        problems.append(f"--history {p}: {problem}")
        return None
    output_file(p, "--history", problems)
    return p


def write_outputs(result: Any, plot: Path | None, history: Path | None,
                  source: str = "") -> None:
    """A run's ``--plot`` and ``--history`` files (a write failure is exit 2, naming the
    option)."""
    from sim.closedloop.figures import write_history, write_run_plot
    from sim.files import OutputWriteError

    for option, path, write in (("--plot", plot, lambda p: write_run_plot(result, p, source)),
                                ("--history", history, lambda p: write_history(result, p))):
        if path is None:
            continue
        try:
            write(path)
        except OSError as exc:  # OutputWriteError included
            text = str(exc) if isinstance(exc, OutputWriteError) else (exc.strerror or str(exc))
            raise ConfigError(f"{option} {path}: cannot write: {text}") from None


def add_override_args(p: argparse.ArgumentParser) -> None:
    """The options that lay settings over a scenario (``run``, ``sim``, ``sil``,
    ``campaign``): ``--vehicle``, ``--entry-altitude-m``/``-ft``, ``--set`` and
    ``--strict``."""
    p.add_argument("--vehicle", metavar="NAME", help="fly this vehicle (a name in "
                   "configs/vehicles or a TOML path) instead of the scenario's")
    alt = p.add_mutually_exclusive_group()
    alt.add_argument("--entry-altitude-m", type=finite("--entry-altitude-m"),
                     help="entry-state altitude, m")
    alt.add_argument("--entry-altitude-ft", type=finite("--entry-altitude-ft"),
                     help="entry-state altitude, ft")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                   help="set a scenario key (SECTION.KEY, e.g. qualification.max_mach=2.0, "
                   "entry.altitude_km=125), a flight-software parameter "
                   "(fsw.deploy_ratio=0.10) or, for a campaign, a dispersion's parameter "
                   "(dispersions.entry_velocity_mps.std=10); repeatable, checked as the "
                   "files are")
    p.add_argument("--strict", action="store_true",
                   help="treat the preflight check's warnings as errors (exit 2)")


#: Named options that set a scenario quantity outside ``--set`` (applied after the file
#: is read): option, its argparse dest, the (section, quantity) it sets.
NAMED_SETTINGS = (("--atmosphere", "atmosphere", ("", "atmosphere")),
                  ("--entry-angle-deg", "entry_angle_deg", ("entry", "flight_path_angle")),
                  ("--entry-velocity-mps", "entry_velocity_mps", ("entry", "velocity")),
                  ("--seed", "seed", ("", "seed")),
                  ("--fsw", "fsw", ("", "fsw")))


def overrides_from_args(args: argparse.Namespace, problems: list[str]) -> Any:
    """The :class:`sim.closedloop.scenario.Overrides` that :func:`add_override_args`'
    options give (problems appended; no overrides on failure).

    A quantity set twice (two units of one key, a named option and ``--set`` of the same
    key) is refused, naming both as typed: it is never resolved by order."""
    from sim.closedloop.scenario import NO_OVERRIDES, parse_settings, setting_quantity

    settings = list(args.settings)
    given = [f"--set {x}" for x in settings]
    # the named options are settings too, so they are recorded and checked alike
    if args.vehicle is not None:
        settings.insert(0, f"vehicle={json.dumps(args.vehicle)}")
        given.insert(0, f"--vehicle {args.vehicle}")
    for unit in ("m", "ft"):
        value = getattr(args, f"entry_altitude_{unit}")
        if value is not None:
            settings.insert(0, f"entry.altitude_{unit}={value!r}")
            given.insert(0, f"--entry-altitude-{unit} {value:g}")
    # the options applied after the file is read conflict with a --set of their quantity
    set_keys = {setting_quantity(x.partition("=")[0].strip()): x for x in args.settings}
    for option, dest, quantity in NAMED_SETTINGS:
        value = getattr(args, dest, None)
        if value is not None and quantity in set_keys:
            problems.append(f"{option} {value} and --set {set_keys[quantity]} both set "
                            f"{'.'.join(q for q in quantity if q)}; give one")
    if not settings:
        return NO_OVERRIDES
    try:
        return parse_settings(settings, given_as=given)
    except ConfigError as exc:
        problems.extend(exc.problems)
        return NO_OVERRIDES


def add_scenario_args(p: argparse.ArgumentParser) -> None:
    """The options that name a closed-loop scenario (``run``, ``simulate``, ``sil``)."""
    p.add_argument("--scenario", help="scenario TOML (default configs/scenarios/nominal.toml)")
    p.add_argument("--atmosphere", help="override the atmosphere (G, H, I, J, ...)")
    p.add_argument("--entry-angle-deg", type=finite("--entry-angle-deg"))
    p.add_argument("--entry-velocity-mps", type=finite("--entry-velocity-mps"))
    p.add_argument("--fault", help="add the faults of a scenario id (e.g. F2; see "
                   "`chute scenario list`)")
    p.add_argument("--seed", type=int)
    p.add_argument("--fsw", metavar="FILE", help="fly this flight-software parameter file "
                   "(configs/fsw format, or a name there) instead of the scenario's")
    add_override_args(p)


def scenario_from_args(args: argparse.Namespace, problems: list[str]) -> Any:
    """The scenario :func:`add_scenario_args`' options name (problems appended, None on
    failure)."""
    from sim.closedloop.scenario import load_scenario, read_scenario_table

    if args.seed is not None and not (0 <= args.seed < 2**63):
        problems.append(f"--seed = {args.seed} is out of range; allowed [0, 2^63)")
    extra = None
    if args.fault:
        try:
            extra = read_scenario_table(args.fault).get("faults", [])
            if not extra:
                problems.append(f"--fault {args.fault}: that scenario injects no faults "
                                "(see `chute scenario list`)")
        except ConfigError as exc:
            problems.extend(exc.problems)
    n_before = len(problems)
    overrides = overrides_from_args(args, problems)
    if len(problems) > n_before:
        return None
    scenario = None
    try:
        scenario = load_scenario(args.scenario or "nominal", extra_faults=extra, fsw=args.fsw,
                                 overrides=overrides)
        if args.atmosphere or args.entry_angle_deg is not None or (
                args.entry_velocity_mps is not None):
            scenario = scenario.with_entry(args.atmosphere, args.entry_angle_deg,
                                           args.entry_velocity_mps)
        given = [f"{k}={v}" for k, v in (
            ("atmosphere", args.atmosphere), ("entry.flight_path_angle_deg", args.entry_angle_deg),
            ("entry.velocity_mps", args.entry_velocity_mps), ("seed", args.seed)) if v is not None]
        if given:
            # recorded beside --set's, so the result names every setting it flew with
            scenario = scenario.with_overrides(overrides=(*scenario.overrides, *given))
        if args.seed is not None:
            scenario = scenario.with_overrides(seed=args.seed)
    except ConfigError as exc:
        problems.extend(exc.problems)
    return scenario


def preflight_warnings(scenario: Any, strict: bool) -> list[str]:
    """The preflight check of a scenario (:mod:`sim.campaign.preflight`): its warnings
    printed on stderr and returned for ``--json``'s ``warnings``; with ``strict`` they
    are an error (:class:`ConfigError`, exit 2) instead."""
    from sim.campaign.preflight import preflight

    warnings = list(preflight(scenario).warnings)
    if warnings and strict:
        raise ConfigError([f"preflight: {w}" for w in warnings], "--strict")
    for w in warnings:
        print(f"chute: warning: {w}", file=sys.stderr)
    return warnings


def print_run(r: Any) -> None:
    """One closed-loop run's result (a ``RunResult``) for a reader."""
    from sim.units import G0_MPS2

    print(f"scenario {r.scenario} (seed {r.seed}, run {r.run}): ended {r.end_reason} at "
          f"{r.end_time_s:.2f} s; true peak {r.true_peak_decel_mps2:.1f} m/s^2 at "
          f"{r.true_peak_time_s:.2f} s")
    if r.deployed:
        heat = ", ".join(f"{k} {v:.3f}" for k, v in r.deploy_heating_ratio.items())
        ground = (f" ({r.deploy_altitude_above_ground_m:.0f} m above the site's ground at "
                  f"{r.site_elevation_m:.0f} m)" if r.site_elevation_m else "")
        print(f"  DEPLOY ({r.deploy_reason}) at tick {r.deploy_tick} = {r.deploy_time_s:.2f} s: "
              f"V = {r.deploy_velocity_mps:.2f} m/s, h = {r.deploy_altitude_m:.0f} m{ground}, "
              f"Mach {r.deploy_mach:.3f}, q = {r.deploy_dynamic_pressure_pa:.0f} Pa, "
              f"heating ratio {heat}; held peak {r.peak_decel_mps2:.1f} m/s^2 "
              f"({r.peak_decel_mps2 / G0_MPS2:.1f} g)")
    else:
        print("  NO DEPLOY")
    for v in r.verdicts:
        mark = "pass" if v["passed"] else "FAIL"
        if v["name"] == "deployed":
            print(f"  [{mark}] deployed")
        else:
            print(f"  [{mark}] {v['name']} = {v['value']:.6g} {v['op']} {v['limit']:g}")
    if r.faults:
        print(f"  faults: {', '.join(r.faults)}")
    print(f"  events ({len(r.events)}):")
    for e in r.events[:40]:
        print(f"    {e['tick']:>7} {e['time_s']:8.2f} s {e['severity']:<7} {e['name']}: "
              f"{e['message']}")
    if len(r.events) > 40:
        print(f"    ... {len(r.events) - 40} more (see --json)")


class Progress:
    """Campaign progress on stderr, for the runner's ``on_progress`` hook: a tqdm bar
    on a terminal, a plain line every ``interval_s`` (and at the end) otherwise."""

    def __init__(self, interval_s: float = 10.0) -> None:
        self.interval_s = interval_s
        self.bar: Any = None
        self.t0 = time.monotonic()
        self.last = -math.inf

    def __call__(self, done: int, total: int, final: bool) -> None:
        """Report ``done`` of ``total`` runs (``final`` once, at the end)."""
        INTERRUPT.check()  # an interrupt a finalizer swallowed stops the campaign here
        if sys.stderr.isatty():
            if self.bar is None:
                from tqdm import tqdm

                self.bar = tqdm(total=total, initial=done, unit="run", file=sys.stderr,
                                dynamic_ncols=True)
            self.bar.update(done - self.bar.n)
            if final:
                self.bar.close()
            return
        now = time.monotonic()
        if not final and now - self.last < self.interval_s:
            return
        self.last = now
        rate = done / max(now - self.t0, 1e-9)
        eta = (total - done) / rate if rate > 0 else math.inf
        eta_s = f"{eta:.0f} s" if math.isfinite(eta) else "? s"
        print(f"campaign: {done}/{total} runs, {rate:.1f} runs/s, ETA {eta_s}", file=sys.stderr,
              flush=True)

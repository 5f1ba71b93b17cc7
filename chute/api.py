"""chute's Python API: the command line's work as functions, for notebooks and scripts.

Every command that does physics is a thin layer over one function here, so what a
function returns is what the command prints with ``--json`` (``tests/integration/
test_api.py`` checks each pair on the same inputs):

================================  ==========================================
function                          command
================================  ==========================================
:func:`load_scenario`, :func:`fly`  ``chute run [--scenario S] [--set K=V] --json``
:func:`load_campaign`, :func:`campaign`  ``chute campaign NAME --json``
:func:`open_campaign`             ``chute campaign summary DIR --json``
:func:`design`                    ``chute fsw design --mission NAME --json``
:func:`sil`                       ``chute sil --json``
:func:`replay`                    ``chute replay LOG --json``
:func:`flown`                     ``chute flown NAME --json``
================================  ==========================================

Settings are given as keyword arguments with the command line's ``--set`` keys:
``load_scenario("nominal", **{"qualification.max_mach": 2.0}, vehicle="phoenix")`` or,
where a key is a Python name, ``seed=3``; ``SECTION__KEY`` spells ``SECTION.KEY``
(``entry__altitude_km=125``). Bad input raises :class:`InputError` (a
:class:`sim.config.ConfigError`) naming every problem at once, each by its Python
argument (``resume=True``, ``runs=``) rather than a command-line flag.

Tables are pyarrow Tables: ``flight.history.to_pandas()`` and
``result.results.to_pandas()`` give DataFrames once pandas is installed
(``pip install 'chute[pandas]'``; the lock file the demo installs has it).
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from chute.contract import INTERRUPT, Progress
from sim.config import ConfigError

__all__ = [
    "Campaign",
    "Design",
    "Flight",
    "Flown",
    "InputError",
    "Verdict",
    "campaign",
    "design",
    "flown",
    "fly",
    "load_campaign",
    "load_scenario",
    "open_campaign",
    "preflight",
    "replay",
    "settings_text",
    "sil",
]


class InputError(ConfigError):
    """Bad input to an API function, or an output it cannot write: ``problems`` lists
    every one, each naming the function's argument it came from (a
    :class:`sim.config.ConfigError`, so code that catches the command line's errors
    catches these too). ``as_flags`` holds the same problems as the command line says
    them (its flags), for the command that called the function."""

    def __init__(self, problems: list[str] | str, source: str = "",
                 as_flags: list[str] | None = None) -> None:
        super().__init__(problems, source)
        self.as_flags = list(as_flags) if as_flags is not None else list(self.problems)


#: The command line's flags and the Python arguments that say the same (``--resume`` is
#: ``resume=True``; a name ending in ``=`` takes the flag's value, ``--runs 50`` is
#: ``runs=50``); the library below the API names flags, the API names arguments.
ARGUMENTS: dict[str, str] = {
    "--resume": "resume=True", "--preliminary": "preliminary=True",
    "--strict": "strict=True", "--no-alternatives": "alternatives=False",
    "--compare": "compare=True", "--out": "out=", "--runs": "runs=", "--seed": "seed=",
    "--fsw": "fsw=", "--set": "the setting", "--workers": "workers=",
    "--keep-history": "keep_history=", "--require-success": "require_success=",
    "--vehicle": "vehicle=", "--mission": "mission=", "--tlog": "tlog=",
    "--overwrite-tlog": "overwrite_tlog=True", "--only": "only=", "--plots": "plots=",
    "--atmosphere": "atmosphere=", "--scheduler": "scheduler=",
    "--accel-record": "accel_record=", "--plant": "plant=", "--fault": "fault=",
    "--sensitivity": "sensitivity=True", "--signing-key": "signing_key=",
    "--fsw-core": "fsw_core=",
}

#: a flag, and the value typed after it when there is one (a number, a path or a quote)
_FLAG = re.compile(r"(--[a-z][a-z0-9-]*)(?:[ =]([-+]?[0-9./~'\"][^\s:;,)]*))?")


def python_terms(text: str) -> str:
    """A message of the library's, its command-line flags said as this API's arguments
    (:data:`ARGUMENTS`; a flag with no argument here is left as it is)."""
    def said(m: re.Match[str]) -> str:
        name = ARGUMENTS.get(m.group(1))
        if name is None:
            return m.group(0)
        if name.endswith("="):
            return name + m.group(2) if m.group(2) else name[:-1]
        return name + (" " + m.group(2) if m.group(2) else "")

    return _FLAG.sub(said, text)


def _reworded(exc: ConfigError) -> InputError:
    return InputError([python_terms(p) for p in exc.problems], python_terms(exc.source),
                      as_flags=[f"{exc.source}: {p}" if exc.source else p
                                for p in exc.problems])


class _Reworded:
    """``with _Reworded():`` turns a ConfigError (and a campaign's ``CampaignIOError``)
    raised below into an :class:`InputError` in this API's terms."""

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind: Any, exc: BaseException | None, tb: Any) -> bool:
        from sim.files import OutputWriteError

        if isinstance(exc, InputError) or exc is None:
            return False
        if isinstance(exc, ConfigError):
            raise _reworded(exc) from None
        if isinstance(exc, OutputWriteError):
            raise InputError(python_terms(str(exc)), as_flags=[str(exc)]) from None
        return False


# ------------------------------------------------------------------ settings


def _toml_string(text: str) -> str:
    """A TOML basic string: quote, backslash and every control character escaped."""
    out = []
    for ch in text:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_value(key: str, value: Any, problems: list[str]) -> str | None:
    """A Python value as the TOML text ``--set`` reads (``None`` and non-finite floats are
    refused: the files cannot spell them either)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            problems.append(f"{key}={value!r}: not a finite number")
            return None
        return repr(value)
    if isinstance(value, str | Path):
        return _toml_string(str(value))
    if isinstance(value, list | tuple):
        items = [_toml_value(key, v, problems) for v in value]
        return None if None in items else "[" + ", ".join(items) + "]"  # type: ignore[arg-type]
    problems.append(f"{key}={value!r}: a {type(value).__name__} is not a setting's value "
                    "(give a number, a bool, a string or a list of them)")
    return None


def _settings(overrides: Mapping[str, Any], problems: list[str]) -> list[str]:
    out = []
    for key, value in overrides.items():
        name = key.replace("__", ".")
        text = _toml_value(name, value, problems)
        if text is not None:
            out.append(f"{name}={text}")
    return out


def settings_text(overrides: Mapping[str, Any]) -> list[str]:
    """Keyword settings as the ``KEY=VALUE`` strings ``--set`` takes (``SECTION__KEY`` is
    ``SECTION.KEY``; values written as TOML, which the reader reads back exactly).

    Raises
    ------
    InputError
        Naming every value no setting can hold (``None``, NaN, an object) at once.
    """
    problems: list[str] = []
    out = _settings(overrides, problems)
    if problems:
        raise InputError(problems)
    return out


def _overrides(overrides: Mapping[str, Any]) -> Any:
    """The settings as the scenario reader's Overrides; every bad value and every unknown
    key named in one refusal."""
    from sim.closedloop.scenario import NO_OVERRIDES, parse_settings

    problems: list[str] = []
    text = _settings(overrides, problems)
    parsed = NO_OVERRIDES
    if text:
        try:
            parsed = parse_settings(text, option="setting")
        except ConfigError as exc:
            problems.extend(python_terms(p) for p in exc.problems)
    if problems:
        raise InputError(problems)
    return parsed


# ------------------------------------------------------------------ scenarios


def load_scenario(name_or_path: str | Path = "nominal", *, fsw: str | Path | None = None,
                  fault: str | None = None, **overrides: Any) -> Any:
    """A closed-loop scenario, as ``chute run --scenario`` reads it.

    Parameters
    ----------
    name_or_path : str or Path
        A name in ``configs/scenarios`` (``"nominal"``, ``"F2"``) or a TOML file.
    fsw : str or Path, optional
        A flight-software parameter file (or a name in ``configs/fsw``) flown instead of
        the scenario's (``--fsw``).
    fault : str, optional
        Add the faults of this fault scenario (``"F2"``; ``--fault``).
    **overrides
        ``--set`` settings: ``vehicle="phoenix"``, ``seed=3``, ``atmosphere="H"``,
        ``**{"qualification.max_mach": 2.0}``, ``entry__altitude_km=125``.

    Returns
    -------
    sim.closedloop.scenario.Scenario

    Raises
    ------
    InputError
        Every problem with the file and the settings, at once.
    """
    from sim.closedloop.scenario import load_scenario as read
    from sim.closedloop.scenario import read_scenario_table

    ov = _overrides(overrides)
    with _Reworded():
        extra = None
        if fault is not None:
            extra = read_scenario_table(fault).get("faults", [])
            if not extra:
                raise InputError(f"fault={fault!r}: that scenario injects no faults")
        return read(name_or_path, extra_faults=extra, fsw=fsw, overrides=ov)


def load_campaign(name_or_path: str | Path, runs: int | None = None, seed: int | None = None,
                  fsw: str | Path | None = None, **overrides: Any) -> Any:
    """A Monte Carlo campaign, as ``chute campaign NAME`` reads it.

    Parameters
    ----------
    name_or_path : str or Path
        A name in ``configs/campaigns`` (``"kaplan-demo"``, ``"pathfinder-class"``) or a
        campaign TOML file.
    runs, seed : int, optional
        Replace the file's run count and root seed (``--runs``, ``--seed``).
    fsw : str or Path, optional
        Fly this flight-software parameter file in every run (``--fsw``).
    **overrides
        ``--set`` settings of the baseline scenario and the dispersions:
        ``**{"dispersions.entry_velocity_mps.std": 10}``.

    Returns
    -------
    sim.campaign.spec.CampaignSpec

    Raises
    ------
    InputError
        Every problem with the file, the values and the settings, at once.
    """
    from sim.campaign.spec import load_campaign as read

    problems = []
    if runs is not None and (isinstance(runs, bool) or not isinstance(runs, int) or runs < 1):
        problems.append(f"runs={runs!r}: must be a whole number >= 1")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)
                             or not 0 <= seed < 2**63):
        problems.append(f"seed={seed!r}: must be a whole number in [0, 2^63)")
    ov = None
    try:
        ov = _overrides(overrides)
    except InputError as exc:
        problems.extend(exc.problems)
    if problems:
        raise InputError(problems)
    with _Reworded():
        return read(name_or_path, runs=runs, seed=seed, fsw=fsw, overrides=ov)


def _scenario(scenario: Any) -> Any:
    return load_scenario(scenario) if isinstance(scenario, str | Path) else scenario


def _spec(spec: Any) -> Any:
    return load_campaign(spec) if isinstance(spec, str | Path) else spec


def preflight(scenario: Any, strict: bool = False) -> list[str]:
    """The preflight check's warnings for a scenario (:mod:`sim.campaign.preflight`: its
    parameters against the nominal truth); with ``strict`` they are refused instead.

    Raises
    ------
    InputError
        ``strict`` and a warning.
    """
    from sim.campaign.preflight import preflight as check

    warnings = list(check(_scenario(scenario)).warnings)
    if warnings and strict:
        raise InputError([f"preflight: {w}" for w in warnings], "strict=True")
    return warnings


# ------------------------------------------------------------------ one flight


class Verdict(NamedTuple):
    """One qualification verdict of a flight: the check, its limit, the value flown."""

    name: str
    limit: Any
    value: Any
    passed: bool
    op: str | None = None


@dataclass
class Flight:
    """One closed-loop flight (:func:`fly`, :func:`sil`).

    Attributes
    ----------
    result : dict
        What ``chute run --json`` (or ``chute sil --json``) prints.
    run : sim.closedloop.flight.RunResult
        The run itself, its per-tick history included when kept.
    """

    result: dict[str, Any]
    run: Any = field(repr=False)

    @property
    def deploy_tick(self) -> int | None:
        """The trigger's deploy tick (None: no deploy)."""
        return self.result["deploy_tick"]

    @property
    def deployed(self) -> bool:
        """The parachute was commanded."""
        return bool(self.result["deployed"])

    @property
    def passed(self) -> bool:
        """Deployed, and every qualification verdict passed."""
        return self.deployed and bool(self.result["passed"])

    @property
    def verdicts(self) -> list[Verdict]:
        """The qualification verdicts as records."""
        return [Verdict(v["name"], v["limit"], v["value"], v["passed"], v.get("op"))
                for v in self.result["verdicts"]]

    @property
    def history(self) -> Any:
        """The per-tick history as a pyarrow Table (columns of
        :func:`sim.closedloop.figures.history_table`, SI units in their names).

        Raises
        ------
        InputError
            The flight kept no history (``history=False``).
        """
        import pyarrow as pa

        from sim.closedloop.figures import history_table

        if self.run.history is None:
            raise InputError("this flight kept no history; fly it with history=True")
        return pa.table(history_table(self.run))

    def plot(self, path: str | Path) -> Path:
        """Write the run's figure (altitude, speed, deceleration, trigger mode) to ``path``
        (PNG, SVG or PDF by its suffix); returns the path."""
        from sim.closedloop.figures import write_run_plot

        if self.run.history is None:
            raise InputError("this flight kept no history; fly it with history=True")
        write_run_plot(self.run, Path(path), "SIL" if "sil" in self.result else "")
        return Path(path)


def fly(scenario: Any = "nominal", fsw: str | Path | None = None, history: bool = True, *,
        plant: str = "3dof", accel_record: str | Path | None = None,
        accel_record_shift_s: float = 0.0, strict: bool = False,
        warnings: list[str] | None = None, fsw_core: str = "python") -> Flight:
    """Fly one closed-loop run: plant, IMU and flight software (``chute run``).

    Parameters
    ----------
    scenario : Scenario, str or Path
        A scenario from :func:`load_scenario`, or its name or file.
    fsw : str or Path, optional
        Fly this flight-software parameter file instead of the scenario's (only with a
        scenario's name or file: a loaded scenario's IMU is built for its own set).
    history : bool
        Keep the per-tick history (:attr:`Flight.history`).
    plant : {"3dof", "jsbsim"}
        The plant: this simulator's 3-DOF, or JSBSim (no history).
    accel_record : str, Path or AccelRecord, optional
        Drive the trigger from a measured accelerometer record (``--accel-record``): its
        file, or one :func:`sim.sensors.record.read_accel_record` read.
    accel_record_shift_s : float
        Shift the record's time, s.
    strict : bool
        Refuse the flight when the preflight check warns.
    warnings : list of str, optional
        The preflight check's warnings when the caller has them already (the command
        line prints them before the flight); None: check here.
    fsw_core : {"python", "c"}
        The trigger's code (``--fsw-core``): the reference, or ``flightsw/c`` (the 3-DOF
        plant, compiled; the same result bit for bit). The result's ``fsw_core`` says
        which flew.

    Returns
    -------
    Flight
    """
    from sim.closedloop.flight import run
    from sim.closedloop.scenario import planar_only_problem

    if fsw is not None:
        if not isinstance(scenario, str | Path):
            raise InputError("fsw=: give it with the scenario's name or file (or to "
                             "load_scenario); a loaded scenario's IMU is built for its set")
        scenario = load_scenario(scenario, fsw=fsw)
    sc = _scenario(scenario)
    problems = []
    if plant not in ("3dof", "jsbsim"):
        problems.append(f"plant={plant!r}: expected '3dof' or 'jsbsim'")
    if plant == "jsbsim" and (history or accel_record is not None):
        problems.append("plant='jsbsim' keeps no history and flies no record; give "
                        "history=False and no accel_record")
    record = None
    if accel_record is not None and not isinstance(accel_record, str | Path):
        record = accel_record  # an AccelRecord read already
    elif accel_record is not None:
        from sim.sensors.record import read_accel_record

        try:
            record = read_accel_record(accel_record)
            if accel_record_shift_s:
                record = record._replace(time_s=record.time_s + accel_record_shift_s)
        except ConfigError as exc:
            problems.extend(f"accel_record: {python_terms(p)}" for p in exc.problems)
    if fsw_core not in ("python", "c"):
        problems.append(f"fsw_core={fsw_core!r}: expected 'python' or 'c'")
    elif fsw_core == "c" and (plant == "jsbsim" or accel_record is not None):
        problems.append("fsw_core='c' flies the 3-DOF plant's compiled loop; give "
                        "plant='3dof' and no accel_record (or fsw_core='python')")
    if sc.entry.model == "rotating" and (plant == "jsbsim" or record is not None):
        problems.append(python_terms(planar_only_problem(
            sc, "plant='jsbsim'" if plant == "jsbsim" else "accel_record")))
    if problems:
        raise InputError(problems)
    if warnings is None:
        warnings = preflight(sc, strict)
    if record is not None:
        from sim.closedloop.recorded import run_recorded

        result = run_recorded(sc, record, history=history)
    elif plant == "jsbsim":
        from sim.jsbsim.plant import run_jsbsim

        result = run_jsbsim(sc)
    else:
        result = run(sc, history=history, fsw_core=fsw_core)
    return Flight({**result.as_dict(), "warnings": warnings}, result)


def sil(scenario: Any = "nominal", *, tlog: str | Path | None = None,
        overwrite_tlog: bool = False, signing_key: str | Path | None = None,
        gcs: str = "udpout:127.0.0.1:14550", telemetry_faults: str | None = None,
        history: bool = True, strict: bool = False,
        warnings: list[str] | None = None, fsw_core: str = "python") -> Flight:
    """Fly one run in software-in-the-loop: the flight computer in its own process behind
    MAVLink on loopback, the simulator in lockstep (``chute sil``).

    Parameters
    ----------
    scenario : Scenario, str or Path
        As for :func:`fly` (planar 3-DOF scenarios only).
    tlog : str or Path, optional
        Record the flight computer's telemetry log here (``--tlog``).
    overwrite_tlog : bool
        Replace an existing log.
    signing_key : str or Path, optional
        A MAVLink 2 signing key file for every link.
    gcs : str
        The ground station's link URL.
    telemetry_faults : str, optional
        Impair the ground link (``--telemetry-faults``: ``"drop=0.1,seed=1"``).
    history : bool
        Keep the per-tick history.
    strict : bool
        Refuse the flight when the preflight check warns.
    warnings : list of str, optional
        The preflight check's warnings, when the caller has them already.
    fsw_core : {"python", "c"}
        The flight computer's trigger code (``chute fsw --core``).

    Returns
    -------
    Flight
        Its ``result`` is what ``chute sil --json`` prints (``"sil"``: the link's record).

    Raises
    ------
    InputError
        Bad arguments or scenario. A link that fails mid-flight raises
        :class:`hil.sil.SilError`.
    """
    from hil.netem import parse_impairment
    from hil.sil import SilOptions, run_sil
    from sim.closedloop.scenario import planar_only_problem

    sc = _scenario(scenario)
    problems = []
    faults = None
    if telemetry_faults is not None:
        try:
            faults = parse_impairment(telemetry_faults)
        except ValueError as exc:
            problems.append(f"telemetry_faults: {exc}")
    if tlog is not None and Path(tlog).exists() and not overwrite_tlog:
        problems.append(f"tlog={str(tlog)!r}: exists; give overwrite_tlog=True to replace it")
    if signing_key is not None and not Path(signing_key).is_file():
        problems.append(f"signing_key={str(signing_key)!r}: no such file")
    if fsw_core not in ("python", "c"):
        problems.append(f"fsw_core={fsw_core!r}: expected 'python' or 'c'")
    if problem := planar_only_problem(sc, "sil()"):
        problems.append(python_terms(problem))
    if problems:
        raise InputError(problems)
    if warnings is None:
        warnings = preflight(sc, strict)
    opts = SilOptions(gcs_url=gcs, tlog=Path(tlog) if tlog else None,
                      overwrite_tlog=overwrite_tlog,
                      signing_key_file=Path(signing_key) if signing_key else None,
                      telemetry_faults=faults, history=history, fsw_core=fsw_core)
    result, record = run_sil(sc, opts)
    return Flight({**result.as_dict(), "sil": record, "warnings": warnings}, result)


def replay(tlog: str | Path, speed: float | None = None, core: str = "python"
           ) -> dict[str, Any]:
    """Replay a SIL or HIL telemetry log into a fresh flight computer and compare every
    output with the logged one (``chute replay LOG --json``).

    Parameters
    ----------
    tlog : str or Path
        The flight computer's log.
    speed : float, optional
        Pace the feed at this multiple of the log's real time (None: at once).
    core : {"python", "c"}
        The fresh flight computer's trigger code (``--core``).

    Returns
    -------
    dict
        ``identical``, ``first_difference`` (the first differing record and field),
        ``outputs_compared``, ``deploy_tick``, ...

    Raises
    ------
    InputError
        The log is missing, damaged or not a telemetry log.
    """
    from hil.replay import replay_compare
    from hil.tlog import TlogError

    try:
        return replay_compare(tlog, speed=speed, core=core).as_dict()
    except TlogError as exc:
        raise InputError(str(exc)) from None


@dataclass
class Flown:
    """A vehicle that flew, flown again (:func:`flown`): ``result`` is what
    ``chute flown NAME --json`` prints."""

    result: dict[str, Any]
    report: Any = field(repr=False)

    def plot(self, path: str | Path) -> Path:
        """Write the flown-against-simulated figure to ``path``; returns the path."""
        from sim.flown.report import write_flown_plot

        write_flown_plot(self.report, Path(path))
        return Path(path)


def flown(name: str | Path = "pathfinder", fsw: str | Path | None = None,
          atmosphere: str | None = None) -> Flown:
    """A flown entry reconstructed and flown again, its measured accelerometer record
    through the trigger (``chute flown NAME``).

    Parameters
    ----------
    name : str or Path
        A name in ``configs/flown`` (``"pathfinder"``) or an entry's directory.
    fsw : str or Path, optional
        The trigger's parameter file (default: the entry's designed set).
    atmosphere : str, optional
        Fly this atmosphere model instead of the one measured in flight.
    """
    from sim.flown.data import load_flown
    from sim.flown.report import flown_report
    from sim.fsw_config import check_fsw_values, load_fsw_values, resolve_fsw_path
    from sim.physics.atmosphere import available_atmospheres

    problems = []
    if atmosphere is not None and atmosphere not in available_atmospheres():
        problems.append(f"atmosphere={atmosphere!r}: unknown; valid: "
                        + ", ".join(available_atmospheres()))
    entry = params = None
    try:
        entry = load_flown(name)
    except ConfigError as exc:
        problems.extend(exc.problems)
    chosen = fsw if fsw is not None else (entry.default_fsw if entry else None)
    if chosen is not None:
        try:
            params = check_fsw_values(load_fsw_values(chosen), f"fsw={str(chosen)!r}")
            chosen = resolve_fsw_path(chosen).stem if fsw is None else chosen
        except ConfigError as exc:
            problems.extend(exc.problems)
    if problems or entry is None or params is None:
        raise InputError(problems)
    report = flown_report(entry, params, str(chosen), atmosphere=atmosphere)
    return Flown(report.result, report)


# ------------------------------------------------------------------ campaigns


def _progress(progress: bool | Callable[[int, int, bool], None]
              ) -> Callable[[int, int, bool], None] | None:
    if callable(progress):
        return progress
    return Progress() if progress else None


@dataclass
class Campaign:
    """A campaign's results (:func:`campaign`, :func:`open_campaign`).

    Attributes
    ----------
    summary : dict
        What ``chute campaign --json`` (or ``campaign summary DIR --json``) prints.
    out : Path
        The results directory (``results.parquet``, ``manifest.json``).
    """

    summary: dict[str, Any]
    out: Path

    @property
    def results(self) -> Any:
        """Every run's row as a pyarrow Table (``.to_pandas()`` for a DataFrame)."""
        import pyarrow.parquet as pq

        return pq.read_table(self.out / "results.parquet")

    @property
    def passed_gate(self) -> bool | None:
        """The qualification gate's verdict (None: the campaign has no gate)."""
        gate = self.summary.get("gate")
        return None if gate is None else bool(gate["passed"])

    def write_report(self, out: str | Path) -> list[str]:
        """Write the campaign's review report (:mod:`chute.review`) into directory ``out``:
        ``report.html`` and each figure as PNG and SVG; the files written (also in
        ``summary["report_files"]``)."""
        from chute.review import write_campaign_report

        return write_campaign_report(self.summary, self.out, Path(out))

    def sensitivity(self) -> dict[str, Any]:
        """What each dispersed input contributes to each deploy quantity's variance
        (:mod:`sim.campaign.sensitivity`; ``campaign summary --sensitivity``).

        Raises
        ------
        InputError
            The results cannot be ranked (too few runs for the inputs, one input).
        """
        from sim.campaign.sensitivity import SensitivityError, refusals, sensitivity_from_table

        try:
            s = sensitivity_from_table(self.results)
        except SensitivityError as exc:
            raise InputError(f"sensitivity: {exc}") from None
        if refused := refusals(s):
            raise InputError([f"sensitivity: {r}" for r in refused])
        return s


def campaign(spec: Any, out: str | Path | None = None, resume: bool = False,
             workers: int | None = None, progress: bool | Callable[[int, int, bool], None]
             = False, *, keep_history: int = 0, scheduler: str | None = None,
             require_success: float | None = None, plots: str | Path | None = None,
             strict: bool = False, warnings: list[str] | None = None,
             fsw_core: str = "python") -> Campaign:
    """Run (or, with ``resume``, complete) a Monte Carlo campaign (``chute campaign``).

    Parameters
    ----------
    spec : CampaignSpec, str or Path
        From :func:`load_campaign`, or a campaign's name or file.
    out : str or Path, optional
        Results directory (default ``out/campaigns/NAME``). A directory holding this
        campaign's results is refused unless ``resume``.
    resume : bool
        Complete the directory's campaign, recomputing only missing chunks.
    workers : int, optional
        Worker threads (default: every core). Results are bit-identical for any count.
    progress : bool or callable
        A progress bar on stderr, or ``progress(done, total, final)``.
    keep_history : int
        Keep the per-tick history of the first N runs.
    scheduler : str, optional
        A Dask scheduler ``tcp://HOST:PORT`` to spread chunks over.
    require_success : float, optional
        The qualification gate (default: the campaign file's ``require_success``).
    plots : str or Path, optional
        Write the campaign's figures into this directory.
    strict : bool
        Refuse the campaign when the preflight check warns.
    warnings : list of str, optional
        The baseline's preflight warnings, when the caller has them already.
    fsw_core : {"python", "c"}
        The trigger's code every run flies (``--fsw-core``): the reference, or
        ``flightsw/c`` through a compiled call (the same rows bit for bit). The summary
        and the manifest name it (``fsw_core``); a directory holds one core's results.

    Returns
    -------
    Campaign
    """
    from dataclasses import replace

    from sim.campaign.runner import run_campaign
    from sim.campaign.spec import gate_problem

    spec = _spec(spec)
    problems = []
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        problems.append(f"workers={workers!r}: must be a whole number >= 1")
    if not isinstance(keep_history, int) or keep_history < 0:
        problems.append(f"keep_history={keep_history!r}: must be a whole number >= 0")
    if require_success is not None and (p := gate_problem(require_success, "require_success")):
        problems.append(p)
    if fsw_core not in ("python", "c"):
        problems.append(f"fsw_core={fsw_core!r}: expected 'python' or 'c'")
    if problems:
        raise InputError(problems)
    spec = replace(spec, fsw_core=fsw_core)
    if warnings is None:
        warnings = preflight(spec.baseline, strict)
    where = Path(out) if out is not None else Path("out") / "campaigns" / spec.name
    with _Reworded():
        summary = run_campaign(spec, where, workers=workers, scheduler=scheduler,
                               resume=resume, keep_history=keep_history,
                               on_progress=_progress(progress), warnings=warnings)
    summary["warnings"] = warnings
    summary["overrides"] = list(spec.baseline.overrides)
    # deploy altitudes are above the datum; the floor was applied above this ground
    summary["site_elevation_m"] = spec.baseline.case.ground_altitude_m
    summary["inputs"] = _provenance(spec)["inputs"]
    if plots is not None:
        summary["plots"] = _campaign_plots(where, spec, Path(plots))
    gate = require_success if require_success is not None else spec.require_success
    return Campaign(_gated(summary, gate), where)


def _gated(summary: dict[str, Any], gate: float | None) -> dict[str, Any]:
    from sim.campaign.results import qualification_gate

    if gate is not None:
        summary["gate"] = qualification_gate(summary, gate)
    return summary


def _campaign_plots(out: Path, spec: Any, plots: Path) -> list[str]:
    """Write a results directory's figures into ``plots``; their paths.

    Raises
    ------
    InputError
        The directory cannot be written.
    """
    import pyarrow.parquet as pq

    from sim.campaign.plots import write_plots

    try:
        return write_plots(pq.read_table(out / "results.parquet"), spec.baseline, plots,
                           [a.column for a in spec.sweep])
    except OSError as exc:
        why = exc.strerror or str(exc)
        raise InputError(f"plots={str(plots)!r}: cannot write: {why}",
                         as_flags=[f"--plots {plots}: cannot write: {why}"]) from None


def open_campaign(out: str | Path, *, sensitivity: bool = False,
                  require_success: float | None = None,
                  plots: str | Path | None = None) -> Campaign:
    """A finished campaign's results directory, checked and summarised again
    (``chute campaign summary DIR``).

    Parameters
    ----------
    out : str or Path
        The directory :func:`campaign` wrote.
    sensitivity : bool
        Add the variance shares (``summary["sensitivity"]``).
    require_success : float, optional
        Judge the results against this gate.
    plots : str or Path, optional
        Write the campaign's figures (and, with ``sensitivity``, its chart) here.

    Raises
    ------
    InputError
        The directory is missing, incomplete or its results' sha256 differs from the
        manifest's.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    from sim.campaign.results import ResultStore, summarise
    from sim.campaign.spec import gate_problem

    if require_success is not None and (p := gate_problem(require_success, "require_success")):
        raise InputError(p)
    store = ResultStore(Path(out))
    try:
        # the results are the manifest's: same bytes (sha256) or refused, naming the file
        manifest = store.verified_results()
    except OSError as exc:  # CampaignIOError: missing, malformed, incomplete or corrupt
        raise InputError(python_terms(str(exc)), as_flags=[str(exc)]) from None
    try:
        table = pq.read_table(store.results_path)
    except (OSError, pa.ArrowException) as exc:
        raise InputError(f"{store.results_path}: unreadable ({exc})") from None
    summary = summarise(table, manifest.get("sweep_columns") or [])
    summary.update({"overrides": manifest.get("overrides", []),
                    "warnings": manifest.get("warnings", []),
                    "campaign": manifest.get("campaign"), "root_seed": manifest.get("root_seed"),
                    # a directory written before the rotating kernel flew the planar model
                    "model": manifest.get("model", "planar"),
                    "config_hash": manifest.get("config_hash"),
                    "code_version": manifest.get("code_version"),
                    "inputs": manifest.get("input_files", []),
                    "results": str(store.results_path), "manifest": str(store.manifest_path)})
    if plots is not None:
        from sim.campaign.spec import load_campaign as read
        from sim.closedloop.scenario import parse_settings

        with _Reworded():
            spec = read(manifest["campaign_path"],
                        overrides=parse_settings(manifest.get("overrides") or []))
        summary["plots"] = _campaign_plots(store.root, spec, Path(plots))
    result = Campaign(summary, store.root)
    if sensitivity:
        schema = manifest.get("schema_version")
        try:
            summary["sensitivity"] = result.sensitivity()
        except InputError as exc:
            raise InputError([f"{p} ({store.root} holds results of schema {schema!r})"
                              for p in exc.problems],
                             as_flags=[f"--{p} ({store.root} holds results of schema "
                                       f"{schema!r})" for p in exc.problems]) from None
        if plots is not None:
            from sim.campaign.sensitivity import plot_sensitivity

            png = Path(plots) / "sensitivity.png"
            plot_sensitivity(summary["sensitivity"], png,
                             f"{manifest.get('campaign')}: deploy sensitivity "
                             f"({summary['runs']} runs)")
            summary["plots"].append(str(png))
    _gated(summary, require_success)
    return result


# ------------------------------------------------------------------ design


@dataclass
class Design:
    """A corridor design of the trigger's mission-dependent parameters (:func:`design`).

    Attributes
    ----------
    report : dict
        What ``chute fsw design --mission NAME --json`` prints: ``parameters``,
        ``rationale``, ``verification``, ``starting``, ``sensitivity`` (or, refused,
        ``problems``, ``binding_limit``, ``nominal_window``, ``alternatives``).
    text : str or None
        The parameter file (TOML) the design writes; None when refused.
    """

    report: dict[str, Any]
    text: str | None = field(default=None, repr=False)

    @property
    def qualified(self) -> bool:
        """Verified over enough runs for its 3-sigma tails."""
        return bool(self.report.get("qualified"))

    @property
    def refused(self) -> bool:
        """No set qualifies the mission (see ``problems`` and ``alternatives``)."""
        return self.text is None

    @property
    def parameters(self) -> dict[str, Any]:
        """The designed parameter values by name (SI)."""
        return self.report.get("parameters", {})

    @property
    def rationale(self) -> dict[str, dict[str, Any]]:
        """Each designed parameter's rule, inputs and value."""
        return self.report.get("rationale", {})

    @property
    def verification(self) -> dict[str, Any]:
        """The designed set flown through the corridor: P(success), margins, reasons."""
        return self.report.get("verification", {})

    @property
    def problems(self) -> list[str]:
        """Why it was refused (empty when it was not)."""
        return list(self.report.get("problems", []))

    def write(self, path: str | Path) -> Path:
        """Write the designed parameter file (atomically); returns the path.

        Raises
        ------
        InputError
            The design was refused, or the file cannot be written.
        """
        from sim.files import OutputWriteError, write_atomic

        if self.text is None:
            raise InputError("this design was refused; nothing to write ("
                             + "; ".join(self.problems) + ")")
        target = Path(path)
        if target.suffix != ".toml":
            raise InputError(f"path={str(target)!r}: the file name must end in .toml")
        text = self.text
        try:
            write_atomic(target, lambda p: p.write_text(text))
        except OSError as exc:
            why = str(exc) if isinstance(exc, OutputWriteError) else (exc.strerror or str(exc))
            raise InputError(f"path={str(target)!r}: cannot write: {why}") from None
        self.report["out"] = str(target)
        return target

    def write_report(self, out: str | Path) -> list[str]:
        """Write the design-review report (:mod:`chute.review`) into directory ``out``:
        ``report.html`` and each figure as PNG and SVG, refused or not; the files written
        (also in ``report["report_files"]``)."""
        from chute.review import write_design_report

        return write_design_report(self.report, Path(out))

    def plot_sensitivity(self, path: str | Path) -> Path:
        """Write the verification campaign's sensitivity chart; returns the path."""
        from sim.campaign.sensitivity import plot_sensitivity

        if "sensitivity" not in self.report:
            raise InputError("this design has no verification campaign to chart")
        plot_sensitivity(self.report["sensitivity"], Path(path),
                         f"{self.report['mission']}: deploy sensitivity with the designed "
                         f"set ({self.report['runs']} runs)")
        self.report["plot"] = str(path)
        return Path(path)


def _provenance(spec: Any) -> dict[str, Any]:
    """What a campaign or design was built from: every input file with the sha256 of its
    bytes, the configuration hash and the code's version (a review report's provenance)."""
    from sim.campaign.results import code_version

    return {"inputs": [{"path": p, "sha256": d} for p, d in spec.inputs],
            "config_hash": spec.config_hash, "code_version": code_version()}


def _say(progress: bool, head: str) -> Callable[[str], None]:
    def say(text: str) -> None:
        if progress:
            print(f"design: {head}{text} ...", file=sys.stderr)

    return say


def _mission_loader(spec: Any) -> Callable[[list[str], Path | None], Any]:
    """``load(settings, fsw)``: the campaign ``spec`` read again with more ``--set`` items
    laid over its own and another parameter file (:mod:`sim.campaign.feasibility`'s
    loader)."""
    from sim.campaign.spec import load_campaign as read
    from sim.closedloop.scenario import merge_overrides, parse_settings

    own = parse_settings(list(spec.baseline.overrides))

    def load(settings: list[str], fsw: Path | None) -> Any:
        return read(spec.path, runs=spec.runs, seed=spec.seed, fsw=fsw,
                    overrides=merge_overrides(own, parse_settings(settings)))

    return load


def design(mission: Any, runs: int | None = None, seed: int | None = None, *,
           preliminary: bool = False, compare: bool = False, alternatives: bool = True,
           progress: bool = False, **overrides: Any) -> Design:
    """Derive every mission-dependent trigger parameter from the mission's corridor, then
    verify the set by flying it through the corridor (``chute fsw design --mission``).

    Parameters
    ----------
    mission : CampaignSpec, str or Path
        The mission's campaign (its baseline and dispersions are the corridor).
    runs, seed : int, optional
        Corridor runs and root seed (default: the campaign's).
    preliminary : bool
        Allow fewer runs than the 3-sigma tails need (741); the set is then a draft,
        ``qualified`` False.
    compare : bool
        Design and verify with each backup choice alone (``report["comparison"]``).
    alternatives : bool
        When refused, search each knob's nearest value that qualifies.
    progress : bool
        Say what it is doing on stderr.
    **overrides
        ``--set`` settings, as for :func:`load_campaign`.

    Returns
    -------
    Design
        Refused or not: a refused design says why and what would qualify.
    """
    from sim.campaign.design import (
        DesignInfeasibleError,
        parameters_toml,
        runs_problem,
        verification_problems,
        verify,
        verify_designed,
    )
    from sim.campaign.design import design as derive
    from sim.campaign.sensitivity import sensitivity_from_table
    from sim.closedloop.scenario import planar_only_problem

    if isinstance(mission, str | Path):
        spec = load_campaign(mission, runs=runs, seed=seed, **overrides)
    else:
        if runs is not None or seed is not None or overrides:
            raise InputError("runs=, seed= and settings go with the mission's name or file "
                             "(or to load_campaign), not with a loaded campaign")
        spec = mission
    problems = []
    if rotating := planar_only_problem(spec.baseline, "design() (its truth corridor)"):
        problems.append(rotating)
    if few := runs_problem(spec.runs, preliminary):
        problems.append(python_terms(few))
    if problems:
        raise InputError(problems)
    load = _mission_loader(spec)
    options = _DesignOptions(compare=compare, alternatives=alternatives, progress=progress)
    if progress:
        print(f"design: flying {spec.runs} corridor runs' truth ...", file=sys.stderr)
    try:
        d = derive(spec)
    except DesignInfeasibleError as exc:
        return _refused(spec, load, options, exc.problems, exc.binding, exc.report)
    INTERRUPT.check()
    if progress:
        print(f"design: verifying over {spec.runs} runs (designed and starting sets) ...",
              file=sys.stderr)
    check = verify_designed(d, spec.name, lambda path: load([], path))
    INTERRUPT.check()
    base = verify(spec)
    table = check.pop("table")
    base.pop("table")
    report = {"mission": spec.name, "runs": spec.runs, "seed": spec.seed,
              "overrides": list(spec.baseline.overrides),
              "parameters": {k: d.parameters[k] for k in d.parameters
                             if k != "description"},
              "rationale": d.rationale, "invalid_draws": d.invalid_draws,
              "verification": check,
              "starting_parameters": {k: d.starting[k] for k in d.starting
                                      if k != "description"},
              "starting": base, "sensitivity": sensitivity_from_table(table),
              **_provenance(spec)}
    binding, problems = verification_problems(check)
    if problems:
        return _refused(spec, load, options, problems, binding, report)
    draft = runs_problem(spec.runs, False) is not None
    report["qualified"] = not draft
    report["preliminary"] = draft
    report.update(_comparison(spec, load, options))
    return Design(report, parameters_toml(d.parameters, d, spec.name, preliminary=draft,
                                          runs=spec.runs))


@dataclass(frozen=True)
class _DesignOptions:
    compare: bool
    alternatives: bool
    progress: bool


def _refused(spec: Any, load: Callable[..., Any], options: _DesignOptions,
             problems: list[str], binding: str, report: dict[str, Any]) -> Design:
    """A refused design: the binding limit and the problems, the nominal's window in the
    box and (unless not asked) each knob's nearest verified value
    (:mod:`sim.campaign.feasibility`)."""
    from sim.campaign.feasibility import alternatives, nominal_window, window_text

    report = {k: v for k, v in report.items() if k != "table"}
    report.update(_provenance(spec))
    window = nominal_window(spec)
    report["nominal_window"] = {**window, "text": window_text(window)}
    if options.alternatives:
        report["alternatives"] = alternatives(spec, load, _say(options.progress, "refused; "))
    report.update(_comparison(spec, load, options))
    return Design({"qualified": False, "binding_limit": binding, "problems": problems,
                   **report})


def _comparison(spec: Any, load: Callable[..., Any], options: _DesignOptions
                ) -> dict[str, Any]:
    if not options.compare:
        return {}
    from sim.campaign.feasibility import compare_backups

    return {"comparison": compare_backups(spec, load, _say(options.progress, ""))}
